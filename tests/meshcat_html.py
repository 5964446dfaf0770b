"""What a Meshcat page holds: the msgpack commands Meshcat.StaticHtml()
(and a run's meshcat.html) inlines as base64 data: URLs."""

import base64
import re

_BLOB = re.compile(r"data:application/octet-binary;base64,([A-Za-z0-9+/=]+)")


def static_html_commands(html: str) -> list[bytes]:
    """The page's commands, one bytes object each."""
    return [base64.b64decode(blob) for blob in _BLOB.findall(html)]


def static_html_paths(html: str) -> bytes:
    """The commands concatenated, to search for paths and properties."""
    return b"".join(static_html_commands(html))
