"""Build of the compiled loops (``sampeff/_native_loops.c``); the metadata is in pyproject.toml.

IEEE arithmetic in source order (no fast-math, no fused multiply-adds): the loops give the
same bits as the numpy reference paths' arithmetic and as on any other machine.
"""

import sys

from setuptools import Extension, setup

if sys.platform == "win32":
    flags, link = ["/O2", "/fp:precise"], []
else:  # POSIX threads for the threaded coverage and aggregation loops; an index array
    # read through a pointer of the wrong width is an error, not a warning
    flags, link = (
        ["-O2", "-ffp-contract=off", "-fno-fast-math", "-std=c99", "-pthread",
         "-Werror=incompatible-pointer-types"],
        ["-pthread"],
    )  # fmt: skip

setup(
    ext_modules=[
        Extension(
            "sampeff._native_loops",
            ["sampeff/_native_loops.c"],
            extra_compile_args=flags,
            extra_link_args=link,
        )
    ]
)
