"""Pytest configuration shared by the test suite and the doctests."""

from importlib.util import find_spec

# Importing the module entry point would run the command.
collect_ignore = ["rs3kit/__main__.py"]

# torch is optional: without it, NeuralPolicy's doctest cannot run (its tests
# skip themselves with pytest.importorskip).
if find_spec("torch") is None:
    collect_ignore.append("rs3kit/policies/neural.py")
