"""What the tests share (no test imports another test module or conftest.py): paths, experiment files and
bad inputs, runs made once, a headless browser, physics helpers."""
