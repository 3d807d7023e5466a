# firmware_sim: the simavr harness (firmware/sim/harness) that runs the real firmware ELFs for
# firmware/tests/test_fw_sim_*.py, and its own tiny Arduino Wire test firmware (firmware/sim/testfw).
#   make firmware-sim-harness   build/firmware_sim/classhil_sim + testfw.elf + the three sketch ELFs
# relative to the repository root like FW_BUILD, so that the tests' `make build/firmware_sim/classhil_sim`
# names this very rule (an absolute path would be a different target: a stale harness never rebuilt)
FWSIM_BUILD := build/firmware_sim
FWSIM_BIN := $(FWSIM_BUILD)/classhil_sim
FWSIM_SRC := $(wildcard firmware/sim/harness/*.c)
FWSIM_HDR := $(wildcard firmware/sim/harness/*.h)
FWSIM_CFLAGS := -std=gnu11 -O2 -Wall -Wextra -Werror $(shell pkg-config --cflags simavr 2>/dev/null)
FWSIM_LIBS := $(shell pkg-config --libs simavr 2>/dev/null || echo -lsimavr) -lelf -lm

$(FWSIM_BIN): $(FWSIM_SRC) $(FWSIM_HDR) mk/firmware_sim.mk
	@mkdir -p $(@D)
	@test -f /usr/include/simavr/sim_avr.h || { echo "firmware-sim: libsimavr-dev missing; run: sudo bash scripts/install-system-deps.sh"; exit 1; }
	@gcc $(FWSIM_CFLAGS) -Ifirmware/sim/harness $(FWSIM_SRC) -o $@ $(FWSIM_LIBS)

# testfw: Arduino core + Wire, built here so that the harness can be checked without the sketches.
FWSIM_ARDUINO ?= /usr/share/arduino/hardware/arduino/avr
FWSIM_CORE := $(FWSIM_ARDUINO)/cores/arduino
FWSIM_WIRE := $(FWSIM_ARDUINO)/libraries/Wire/src
FWSIM_AVR_FLAGS := -mmcu=atmega328p -DF_CPU=16000000L -DARDUINO=10807 -DARDUINO_AVR_UNO -DARDUINO_ARCH_AVR \
  -DDECIMAL_DIG=__DECIMAL_DIG__ -Os -ffunction-sections -fdata-sections \
  -I$(FWSIM_CORE) -I$(FWSIM_ARDUINO)/variants/standard -I$(FWSIM_WIRE) -I$(FWSIM_WIRE)/utility
FWSIM_TESTFW_SRC := firmware/sim/testfw/testfw.cpp $(FWSIM_WIRE)/Wire.cpp $(FWSIM_WIRE)/utility/twi.c \
  $(addprefix $(FWSIM_CORE)/,wiring.c wiring_digital.c wiring_analog.c hooks.c WInterrupts.c main.cpp \
    HardwareSerial.cpp HardwareSerial0.cpp Print.cpp Stream.cpp WString.cpp abi.cpp new.cpp)
$(FWSIM_BUILD)/testfw.elf: $(FWSIM_TESTFW_SRC) mk/firmware_sim.mk
	@mkdir -p $(FWSIM_BUILD)/testfw_obj
	@set -e; objs=; for f in $(FWSIM_TESTFW_SRC); do \
	  o=$(FWSIM_BUILD)/testfw_obj/$$(basename $$f).o; \
	  case $$f in *.c) avr-gcc -std=gnu11 -w $(FWSIM_AVR_FLAGS) -c $$f -o $$o ;; \
	              *) avr-g++ -std=gnu++11 -fno-exceptions -fno-threadsafe-statics $(FWSIM_AVR_FLAGS) -c $$f -o $$o ;; esac; \
	  objs="$$objs $$o"; done; \
	avr-gcc -mmcu=atmega328p -Os -Wl,--gc-sections -o $@ $$objs

.PHONY: firmware-sim-harness
firmware-sim-harness: $(FWSIM_BIN) $(FWSIM_BUILD)/testfw.elf $(addprefix $(FW_BUILD)/,arduino_mag.elf arduino_gyro.elf helmholtz.elf)

TEST_TARGETS += firmware-sim-harness
