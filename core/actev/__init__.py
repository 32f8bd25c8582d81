"""ActEV: activity names, system-output and reference JSON, and the NIST metrics."""
