"""``./run demo``: the system over a virtual serial pair (see ``demo.__main__``)."""
