"""Subcommands of this area (filled in as it is built)."""


def register(sub):
    pass
