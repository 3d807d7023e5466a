# rt_core simulation (attitude, torques, spacecraft, actuators, sim, config): `make bench` measures one full
# step with every model on, the default configuration, and each model alone (bench/bench_sim.c), and prints
# ratios against NASA 42's published figure and against a Python reference measured in the same run.
# The C conservation test (rt_core/tests/c/test_sim_conservation.c) runs in rt-core-ctest.
.PHONY: sim-bench
SIM_BENCH_BIN := $(BUILD)/sim/bench_sim
$(SIM_BENCH_BIN): bench/bench_sim.c $(wildcard rt_core/src/*.c rt_core/include/chl/*.h firmware/lib/sensor_model/*.[ch])
	@$(MAKE) --no-print-directory -C rt_core lib
	@mkdir -p $(dir $@)
	gcc -std=c11 -O2 -Wall -Wextra -D_GNU_SOURCE -Irt_core/include -Ifirmware/lib/sensor_model -o $@ bench/bench_sim.c \
	    rt_core/build/$(shell gcc -dumpmachine)/libchl.a -lerfa -lm -lpthread

sim-bench: $(SIM_BENCH_BIN) cffi
	@$(PY) bench/bench_sim.py $(SIM_BENCH_BIN)
BENCH_TARGETS += sim-bench
