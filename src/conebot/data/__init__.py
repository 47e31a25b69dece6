"""The shipped cells, loaded by name with :func:`conebot.load_cell`: ``default``, ``compact``."""
