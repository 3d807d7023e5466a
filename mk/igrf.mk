# IGRF (rt_core/src/igrf*.c): the generated coefficient tables must match the official .SHC files,
# and `make bench` measures one degree-13 evaluation in C against ppigrf.
.PHONY: igrf-gen-check igrf-bench
igrf-gen-check:
	@$(PY) rt_core/gen/igrf_gen.py --check
TEST_TARGETS += igrf-gen-check

IGRF_BENCH_BIN := $(BUILD)/igrf/bench_igrf
IGRF_BENCH_SRC := rt_core/bench/bench_igrf.c rt_core/src/igrf.c rt_core/src/igrf_coeffs.c
$(IGRF_BENCH_BIN): $(IGRF_BENCH_SRC) rt_core/src/igrf_coeffs.h rt_core/include/chl/igrf.h rt_core/include/chl/status.h
	@mkdir -p $(dir $@)
	gcc -std=c11 -O2 -Wall -Wextra -D_POSIX_C_SOURCE=200809L -Irt_core/include -o $@ $(IGRF_BENCH_SRC) -lerfa -lm

igrf-bench: $(IGRF_BENCH_BIN) cffi
	@$(PY) bench/bench_igrf.py $(IGRF_BENCH_BIN)
BENCH_TARGETS += igrf-bench
