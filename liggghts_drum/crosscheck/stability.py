"""Placeholder (being written)."""


def records(out_dir, quick):
    return []
