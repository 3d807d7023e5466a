# NRLMSISE-00 (rt_core/src/nrlmsise00.c): `make bench` measures the C cost per call and its ratio
# against pymsis (NRL's Fortran). Its tests are pytest files rt_core/tests/test_atmosphere_msis_*.py.
.PHONY: msis-bench
MSIS_BENCH_BIN := $(BUILD)/msis/bench_msis
MSIS_BENCH_SRC := bench/bench_msis.c rt_core/src/nrlmsise00.c rt_core/src/nrlmsise00_data.c \
                  rt_core/src/atmosphere.c rt_core/src/time.c rt_core/src/frames.c rt_core/src/status.c
$(MSIS_BENCH_BIN): $(MSIS_BENCH_SRC) rt_core/src/nrlmsise00_data.h $(wildcard rt_core/include/chl/*.h)
	@mkdir -p $(dir $@)
	gcc -std=c11 -O2 -Wall -Wextra -D_POSIX_C_SOURCE=200809L -Irt_core/include -o $@ $(MSIS_BENCH_SRC) -lerfa -lm

msis-bench: $(MSIS_BENCH_BIN) cffi
	@$(PY) bench/bench_msis.py $(MSIS_BENCH_BIN)
BENCH_TARGETS += msis-bench
