"""Reading a run's raw framed telemetry log and exporting it as a table."""
