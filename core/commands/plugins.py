"""`traffic3d plugins`: every plugin found (built in, entry points), its stages and its settings."""

import argparse

HELP = "list the plugins, their stage and settings"


def add_arguments(p: argparse.ArgumentParser) -> None:
    """No options."""


def main(_args: argparse.Namespace) -> int:
    """Run `traffic3d plugins` with the parsed arguments; returns the exit code."""
    from traffic3d.core.runtime.config import StageConfig
    from traffic3d.core.runtime.plugin_listing import describe_plugins

    workers = StageConfig.model_fields["workers"]
    print(f"detector.workers: int = {workers.default}  {workers.description} (any detector plugin)")
    for entry in describe_plugins():
        print(f"{entry['name']}  [{', '.join(entry['stages']) or 'no stage'}]  ({entry['origin']})")
        if entry.get("error"):
            print(f"    cannot load: {entry['error']}")
        for field in entry["fields"]:
            print(f"    {field['name']}: {field['type']} = {field['default']}  {field['description']}")
    return 0
