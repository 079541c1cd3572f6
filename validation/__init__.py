"""Validation campaigns: the library checked against independent references.

Run one with ``python -m validation.<name>``; each is also part of the test suite.
"""
