"""Many runs as one dataset: the catalogue of an archive's runs, and SQL over their logs."""
