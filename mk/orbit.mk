# orbit (TLE parsing, SGP4/SDP4: rt_core/src/tle.c, sgp4.c, sgp4_deep.c). Tests: rt_core/tests/test_sgp4_*.py
# (pytest) and rt_core/tests/c/test_sgp4.c (rt-core-ctest). `make bench`: the cost of one C call and
# Tle.propagate_many against python-sgp4's Satrec.sgp4_array over 1e6 times, in the same run.
.PHONY: sgp4-bench
SGP4_BENCH_BIN := $(BUILD)/orbit/bench_sgp4
SGP4_BENCH_SRC := rt_core/bench/bench_sgp4.c rt_core/src/sgp4.c rt_core/src/sgp4_deep.c rt_core/src/tle.c \
                  rt_core/src/status.c
$(SGP4_BENCH_BIN): $(SGP4_BENCH_SRC) rt_core/src/sgp4_deep.h rt_core/include/chl/sgp4.h \
                   rt_core/include/chl/tle.h rt_core/include/chl/status.h rt_core/include/chl/jd.h
	@mkdir -p $(dir $@)
	gcc -std=c11 -O2 -Wall -Wextra -D_POSIX_C_SOURCE=200809L -Irt_core/include -o $@ $(SGP4_BENCH_SRC) -lerfa -lm

sgp4-bench: $(SGP4_BENCH_BIN) cffi
	@$(PY) bench/bench_sgp4.py $(SGP4_BENCH_BIN)
BENCH_TARGETS += sgp4-bench
