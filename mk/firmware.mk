# firmware: the three Arduino sketches built with Debian's AVR toolchain (gcc-avr 5.4, avr-libc,
# arduino-core-avr), the simavr harness, and the firmware tests.
#   make firmware           build/firmware/<sketch>.elf/.hex, prints flash/RAM, fails over 28 KB / 1.5 KB
#   make firmware-lib-check every firmware/lib C file warning-free for host gcc, aarch64 and avr-gcc
# The firmware pytest files (firmware/tests/test_fw_*.py) run in `make pytest`. The simavr harness
# (firmware/sim/) and its tests belong to the harness engineer's fragment; they need the ELFs above.
# relative to the repository root (where make runs), so that `make build/firmware/arduino_mag.elf` works
FW_BUILD := build/firmware
ARDUINO_AVR ?= /usr/share/arduino/hardware/arduino/avr
FW_CORE_DIR := $(ARDUINO_AVR)/cores/arduino
FW_VARIANT_DIR := $(ARDUINO_AVR)/variants/standard
FW_SKETCHES := arduino_mag arduino_gyro helmholtz
FW_FLASH_MAX := 28672
FW_RAM_MAX := 1536

AVR_CC := avr-gcc
AVR_CXX := avr-g++
AVR_AR := avr-ar
# -DDECIMAL_DIG: gcc-avr 5.4's float.h lacks it and the Arduino core's Print needs it.
# SM_DELAY_MAX / CHP_RX_BUF_SIZE size (uart.h its own rings) the RAM buffers; every unit sees the same.
FW_AVR_DEFS := -mmcu=atmega328p -DF_CPU=16000000L -DARDUINO=10813 -DARDUINO_AVR_UNO -DARDUINO_ARCH_AVR \
  -DDECIMAL_DIG=__DECIMAL_DIG__ -DSM_DELAY_MAX=8 -DCHP_RX_BUF_SIZE=112
FW_AVR_INC := -I$(FW_CORE_DIR) -I$(FW_VARIANT_DIR) -Ifirmware/lib -Ifirmware/lib/sensor_model -Iprotocol/c \
  -Ifirmware/avr_common
FW_AVR_OPT := -Os -ffunction-sections -fdata-sections
FW_AVR_CFLAGS := $(FW_AVR_DEFS) $(FW_AVR_INC) $(FW_AVR_OPT) -std=gnu11
FW_AVR_CXXFLAGS := $(FW_AVR_DEFS) $(FW_AVR_INC) $(FW_AVR_OPT) -std=gnu++11 -fno-exceptions -fno-threadsafe-statics
FW_WARN := -Wall -Wextra -Werror

FW_CORE_SRC := $(wildcard $(FW_CORE_DIR)/*.c $(FW_CORE_DIR)/*.cpp $(FW_CORE_DIR)/*.S)
FW_CORE_OBJ := $(patsubst $(FW_CORE_DIR)/%,$(FW_BUILD)/core/%.o,$(FW_CORE_SRC))
FW_LIB_SRC := $(wildcard firmware/lib/*/*.c) $(wildcard protocol/c/*.c) firmware/avr_common/twi_slave.c firmware/avr_common/uart.c
FW_LIB_OBJ := $(patsubst %,$(FW_BUILD)/obj/%.o,$(FW_LIB_SRC))
FW_HEADERS := $(wildcard firmware/lib/*/*.h firmware/lib/*/*.inc protocol/c/*.h firmware/avr_common/*.h)

$(FW_BUILD)/core/%.c.o: $(FW_CORE_DIR)/%.c
	@mkdir -p $(@D)
	@$(AVR_CC) $(FW_AVR_CFLAGS) -c $< -o $@
$(FW_BUILD)/core/%.cpp.o: $(FW_CORE_DIR)/%.cpp
	@mkdir -p $(@D)
	@$(AVR_CXX) $(FW_AVR_CXXFLAGS) -c $< -o $@
$(FW_BUILD)/core/%.S.o: $(FW_CORE_DIR)/%.S
	@mkdir -p $(@D)
	@$(AVR_CC) $(FW_AVR_DEFS) $(FW_AVR_INC) -x assembler-with-cpp -c $< -o $@
$(FW_BUILD)/libcore.a: $(FW_CORE_OBJ)
	@rm -f $@ && $(AVR_AR) rcs $@ $^

$(FW_BUILD)/obj/%.c.o: %.c $(FW_HEADERS)
	@mkdir -p $(@D)
	@$(AVR_CC) $(FW_AVR_CFLAGS) $(FW_WARN) -c $< -o $@
$(FW_BUILD)/libfw.a: $(FW_LIB_OBJ)
	@rm -f $@ && $(AVR_AR) rcs $@ $^

# One sketch: src/main.cpp + libfw.a (only the objects it references) + the Arduino core.
define FW_SKETCH_RULES
$(FW_BUILD)/$(1)/main.cpp.o: firmware/$(1)/src/main.cpp $(FW_HEADERS)
	@mkdir -p $$(@D)
	@$(AVR_CXX) $(FW_AVR_CXXFLAGS) $(FW_WARN) -c $$< -o $$@
$(FW_BUILD)/$(1).elf: $(FW_BUILD)/$(1)/main.cpp.o $(FW_BUILD)/libfw.a $(FW_BUILD)/libcore.a
	@$(AVR_CC) -mmcu=atmega328p -Os -Wl,--gc-sections -o $$@ $$< $(FW_BUILD)/libfw.a $(FW_BUILD)/libcore.a -lm
$(FW_BUILD)/$(1).hex: $(FW_BUILD)/$(1).elf
	@avr-objcopy -O ihex -R .eeprom $$< $$@
endef
$(foreach s,$(FW_SKETCHES),$(eval $(call FW_SKETCH_RULES,$(s))))

FW_ELFS := $(patsubst %,$(FW_BUILD)/%.elf,$(FW_SKETCHES))
FW_HEXS := $(patsubst %,$(FW_BUILD)/%.hex,$(FW_SKETCHES))

.PHONY: firmware-avr firmware-lib-check
firmware-avr: $(FW_HEXS)
	@bash firmware/tools/fw_size.sh $(FW_FLASH_MAX) $(FW_RAM_MAX) $(FW_ELFS)

# The portable library must stay warning-free on every target it is built for.
firmware-lib-check:
	@set -e; for f in $(wildcard firmware/lib/*/*.c); do \
	  gcc -std=c11 -O2 -Wall -Wextra -Wshadow -Werror -Ifirmware/lib -Ifirmware/lib/sensor_model -Iprotocol/c -c $$f -o /dev/null; \
	  aarch64-linux-gnu-gcc -std=c11 -O2 -Wall -Wextra -Wshadow -Werror -Ifirmware/lib -Ifirmware/lib/sensor_model -Iprotocol/c -c $$f -o /dev/null; \
	  $(AVR_CC) $(FW_AVR_CFLAGS) $(FW_WARN) -c $$f -o /dev/null; \
	done; echo "firmware-lib-check: $(words $(wildcard firmware/lib/*/*.c)) files clean (gcc, aarch64-linux-gnu-gcc, avr-gcc)"

# bench: the sensor model's cost per operation on the ATmega328P (simavr, cycle-accurate), with the
# ratio of the ziggurat normal generator to the Box-Muller reference measured in the same run.
FW_BENCH := build/firmware/bench
.PHONY: bench-firmware
bench-firmware:
	@mkdir -p $(FW_BENCH)
	@gcc -std=gnu11 -O2 -Wall -Wextra -I/usr/include/simavr -o $(FW_BENCH)/run bench/bench_fw_avr.c -lsimavr -lelf
	@set -e; for c in 0 1 2 3 4; do \
	  $(AVR_CC) $(FW_AVR_CFLAGS) -DBENCH_AVR -DCASE=$$c -DN=200 -o $(FW_BENCH)/case$$c.elf bench/bench_fw_avr.c \
	    firmware/lib/sensor_model/sensor_model.c -lm; \
	  set -- $$($(FW_BENCH)/run $(FW_BENCH)/case$$c.elf 200 2>/dev/null | tail -1); eval "cyc$$c=$$1 us$$c=$$2"; done; \
	echo "sensor model on the ATmega328P at 16 MHz (simavr, cycle-accurate, N = 200 each):"; \
	echo "  normal number, ziggurat (sm_gauss)        $$us0 us ($$cyc0 cycles)"; \
	echo "  normal number, Box-Muller reference       $$us1 us ($$cyc1 cycles)"; \
	echo "  ratio Box-Muller / ziggurat               $$(awk "BEGIN { printf \"%.2f\", $$cyc1 / $$cyc0 }")x"; \
	echo "  one sample, perfect sensor                $$us2 us"; \
	echo "  one sample, misalignment + scale + bias   $$us3 us"; \
	echo "  one sample, + noise on 3 axes             $$us4 us"
BENCH_TARGETS += bench-firmware

FIRMWARE_TARGETS += firmware-avr
TEST_TARGETS += firmware-lib-check firmware-avr
