"""``python -m protocol``: print the full byte map as markdown."""

from . import byte_map_markdown

print(byte_map_markdown())
