"""The docs' studies that still measure something live: each a ``make bench`` group (``--only NAME``).

Each writes one JSON file with its provenance (``measured``), read by ``tools.docs.numbers``' tables.
"""
