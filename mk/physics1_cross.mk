# physics I on the Raspberry Pi 4 target: rt_core's physics-I C tests (test_sgp4, test_igrf, test_env)
# cross-built with aarch64-linux-gnu-gcc (ERFA linked statically, rt_core/Makefile CROSS=) and run
# under qemu-aarch64; then physics1_dump's results on aarch64 compared with the native ones to a
# relative tolerance of 1e-12 (never bit for bit: arm64 ERFA uses fused multiply-add).
.PHONY: physics1-cross
P1_QEMU := qemu-aarch64 -L /usr/aarch64-linux-gnu
P1_TESTS := test_sgp4 test_igrf test_env
P1_NATIVE := rt_core/build/$(shell gcc -dumpmachine)/tests
P1_CROSS := rt_core/build/aarch64-linux-gnu/tests
physics1-cross:
	@$(MAKE) -s --no-print-directory -C rt_core $(addprefix build/$(shell gcc -dumpmachine)/tests/,physics1_dump)
	@$(MAKE) -s --no-print-directory -C rt_core CROSS=aarch64-linux-gnu- \
	    $(addprefix build/aarch64-linux-gnu/tests/,$(P1_TESTS) physics1_dump)
	@set -e; for t in $(P1_TESTS) physics1_dump; do \
	    if aarch64-linux-gnu-readelf -d $(P1_CROSS)/$$t | grep -q liberfa; then \
	        echo "physics1-cross: $$t links liberfa dynamically (the Pi build must carry ERFA)"; exit 1; fi; done
	@set -e; for t in $(P1_TESTS); do printf 'aarch64 (qemu) '; $(P1_QEMU) $(P1_CROSS)/$$t; done
	@mkdir -p $(BUILD)/physics1
	@$(P1_NATIVE)/physics1_dump > $(BUILD)/physics1/dump_native.txt
	@$(P1_QEMU) $(P1_CROSS)/physics1_dump > $(BUILD)/physics1/dump_aarch64.txt
	@$(PY) rt_core/tests/physics1_cross_compare.py $(BUILD)/physics1/dump_native.txt $(BUILD)/physics1/dump_aarch64.txt
TEST_TARGETS += physics1-cross
