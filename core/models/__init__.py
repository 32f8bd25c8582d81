"""Model files: where they live, and fetching them with a checksum."""
