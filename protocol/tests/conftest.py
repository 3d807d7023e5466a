"""Shared fixtures of the protocol tests: the golden vectors and the C library through cffi."""
import pytest

from classhil.protocol.cbridge import CLib
from classhil.protocol.vectors import load_vectors


@pytest.fixture(scope="session")
def vectors():
    return load_vectors()


@pytest.fixture(scope="session")
def clib():
    return CLib()
