"""`breathless emulator` (filled in as it is built)."""


def register(sub):
    pass
