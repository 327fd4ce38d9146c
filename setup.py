"""Build of kitpipe's one compiled module; everything else is declared in pyproject.toml.

The evaluator's kernel (viewer/_kernel.c) is optional: where it cannot be compiled, kitpipe
installs without it and evaluates in Python alone, with the same results, more slowly.
"""

import hashlib
from pathlib import Path

from setuptools import Extension, setup

KERNEL = "viewer/_kernel.c"
#: the kernel says which source it was built from (the tests check it is the current one)
SOURCE = hashlib.sha256((Path(__file__).parent / KERNEL).read_bytes()).hexdigest()

setup(
    ext_modules=[
        Extension(
            "kitpipe.viewer._kernel",
            [KERNEL],
            define_macros=[("KERNEL_SOURCE", f'"{SOURCE}"')],
            # the kernel's arithmetic must be Python's, operation for operation (no fused
            # multiply-add, no reordering)
            extra_compile_args=["-O2", "-ffp-contract=off", "-fno-fast-math"],
            optional=True,
        )
    ]
)
