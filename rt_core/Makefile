# rt_core: the C11 physics library (libchl.a), the classrt executable and the C unit tests.
#   make -C rt_core                          native build into build/<triple>/
#   make -C rt_core CROSS=aarch64-linux-gnu- Raspberry Pi 4 build (ERFA linked statically)
#   make -C rt_core test                     builds and runs every tests/c/test_*.c
# Sources are found by wildcard, so adding a module never needs an edit here.
CROSS ?=
CC := $(CROSS)gcc
AR := $(CROSS)ar
TRIPLE := $(shell $(CC) -dumpmachine)
OUT := build/$(TRIPLE)
OPT ?= -O2
CFLAGS ?= $(OPT) -g
CFLAGS += -std=c11 -Wall -Wextra -Wshadow -Wno-unused-parameter -Werror=implicit-function-declaration \
          -D_GNU_SOURCE -Iinclude -Irt -I../protocol/c -I../firmware/lib/sensor_model -I../firmware/lib -MMD -MP
ifeq ($(CROSS),)
LDLIBS := -lerfa -lm -lpthread
else
# The Pi build carries ERFA inside the binary, so the Pi needs no liberfa package.
LDLIBS := -Wl,-Bstatic -lerfa -Wl,-Bdynamic -lm -lpthread
LDFLAGS += -L/usr/lib/$(TRIPLE)
endif

# the firmware's Helmholtz library too: classrt checks a cage calibration with the board's own inverse
LIB_SRC := $(wildcard src/*.c) $(wildcard ../firmware/lib/sensor_model/*.c) $(wildcard ../firmware/lib/helmholtz/*.c) \
           $(wildcard ../protocol/c/*.c)
LIB_OBJ := $(patsubst %.c,$(OUT)/obj/%.o,$(subst ../,ext/,$(LIB_SRC)))
# classrt's real-time pieces (rt/, prefix crt_) form their own archive, linked by classrt and the C tests.
RT_SRC := $(wildcard rt/*.c)
RT_OBJ := $(patsubst %.c,$(OUT)/obj/%.o,$(RT_SRC))
APP_SRC := $(wildcard app/*.c)
APP_OBJ := $(patsubst %.c,$(OUT)/obj/%.o,$(APP_SRC))
TEST_SRC := $(wildcard tests/c/test_*.c)
TEST_BIN := $(patsubst tests/c/%.c,$(OUT)/tests/%,$(TEST_SRC))

.PHONY: all lib classrt tests test clean
all: lib $(if $(APP_SRC),classrt)
lib: $(OUT)/libchl.a
classrt: $(OUT)/classrt
tests: $(TEST_BIN)

$(OUT)/obj/%.o: %.c
	@mkdir -p $(dir $@)
	$(CC) $(CFLAGS) -c $< -o $@
$(OUT)/obj/ext/%.o: ../%.c
	@mkdir -p $(dir $@)
	$(CC) $(CFLAGS) -c $< -o $@

$(OUT)/libchl.a: $(LIB_OBJ)
	@mkdir -p $(dir $@)
	rm -f $@ && $(AR) rcs $@ $^

$(OUT)/libcrt.a: $(RT_OBJ)
	@mkdir -p $(dir $@)
	rm -f $@ && $(AR) rcs $@ $^

$(OUT)/classrt: $(APP_OBJ) $(OUT)/libcrt.a $(OUT)/libchl.a
	$(CC) $(LDFLAGS) -o $@ $(APP_OBJ) $(OUT)/libcrt.a $(OUT)/libchl.a $(LDLIBS)

$(OUT)/tests/%: tests/c/%.c $(OUT)/libchl.a $(OUT)/libcrt.a
	@mkdir -p $(dir $@)
	$(CC) $(CFLAGS) -Itests/c -o $@ $< $(OUT)/libcrt.a $(OUT)/libchl.a $(LDLIBS)

# Runs every C test; each prints its own result line and exits non-zero on failure.
test: $(TEST_BIN)
	@fail=0; for t in $(TEST_BIN); do $$t || { echo "FAILED: $$t"; fail=1; }; done; exit $$fail

clean:
	rm -rf build

-include $(shell find $(OUT) -name '*.d' 2>/dev/null)
