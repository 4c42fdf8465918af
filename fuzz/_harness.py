"""Shared by the fuzz targets: run one target under atheris with our refusal contract.

Each target feeds arbitrary bytes to one decoder. The contract is the project's
rule for bad input: a decoder returns a value or raises the one documented
refusal (a ProtocolError subclass with a message); any other exception is a bug
and atheris stops on it, printing the input that found it.
"""

from __future__ import annotations

import sys
from collections.abc import Callable

import atheris


def check_refusal(exc: Exception) -> None:
    """A refusal must say what was wrong: an empty message is a finding."""
    if not str(exc).strip():
        raise RuntimeError(f"{type(exc).__name__} raised without a message")


def run(target: Callable[[bytes], None]) -> None:
    """``python fuzz/fuzz_X.py [libFuzzer options] [CORPUS_DIR ...]``."""
    atheris.Setup(sys.argv, target)
    atheris.Fuzz()
