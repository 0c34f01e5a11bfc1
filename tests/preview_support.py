"""Helpers for the preview tests: decode the commands inlined in an offline preview page."""
import base64
import re

import umsgpack

_BLOB = re.compile(r'"([A-Za-z0-9+/=]{16,})"')


def page_commands(page: str) -> list[dict]:
    """Every meshcat message (msgpack, base64) inlined in a static preview page, decoded."""
    script = page.split("var commands = [", 1)[1].split("];", 1)[0]
    return [umsgpack.unpackb(base64.b64decode(b)) for b in _BLOB.findall(script)]


def ext_array(ext, dtype):
    """A numpy array from meshcat's msgpack extension for typed arrays."""
    import numpy as np

    return np.frombuffer(ext.data, dtype=dtype)
