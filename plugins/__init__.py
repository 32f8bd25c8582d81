"""Built-in plugins, one file each. A file here is a plugin's short name in a run config."""
