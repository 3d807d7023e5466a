# log scan: reading a run's telemetry log back in bulk through the C scanner (protocol/c/chp_log_scan.c),
# against the Python codec path, in the same run (make bench). Its tests are protocol/tests/test_log_scan.py
# and host/tests/test_log_state_columns.py (make pytest).
.PHONY: log-scan-bench
log-scan-bench: $(SETUP_STAMP) cffi
	@cd bench && $(PY) bench_log_scan.py

BENCH_TARGETS += log-scan-bench
