"""The docs room: what writes every measured number and table of docs/ and the README (``tools.docs.numbers``).

Each table module renders one kind of summary file; ``numbers.GENERATORS`` names them all, and
tests/test_docs_tools.py runs every generator on a small fixture.
"""
