# Environment (time, frames, sun, eclipse, atmosphere in rt_core/src): `make bench` measures the
# per-step cost of each C call and its ratio against the full models and astropy/pyerfa.
.PHONY: env-bench
ENV_BENCH_BIN := $(BUILD)/env/bench_env
ENV_BENCH_SRC := bench/bench_env.c rt_core/src/time.c rt_core/src/frames.c rt_core/src/sun.c \
                 rt_core/src/atmosphere.c rt_core/src/nrlmsise00.c rt_core/src/nrlmsise00_data.c \
                 rt_core/src/status.c
$(ENV_BENCH_BIN): $(ENV_BENCH_SRC) $(wildcard rt_core/include/chl/*.h)
	@mkdir -p $(dir $@)
	gcc -std=c11 -O2 -Wall -Wextra -D_POSIX_C_SOURCE=200809L -Irt_core/include -o $@ $(ENV_BENCH_SRC) -lerfa -lm

env-bench: $(ENV_BENCH_BIN) cffi
	@$(PY) bench/bench_env.py $(ENV_BENCH_BIN)
BENCH_TARGETS += env-bench
