# rt_core: C unit tests run as part of `make test`.
.PHONY: rt-core-ctest
rt-core-ctest:
	@$(MAKE) --no-print-directory -C rt_core test
TEST_TARGETS += rt-core-ctest
