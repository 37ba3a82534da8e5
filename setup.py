"""Build the optional compiled loops; everything else is in pyproject.toml.

`contactlog.robot._rigid_body` (C++) is the rigid-body pass; `contactlog.estimators._loops`
(C) the forward filter of the probabilistic estimator and a steps-last gather, and
`contactlog.estimators._foot_terms` (C++) its per-foot measurement terms.

The rigid-body pass uses pinocchio's C++ headers from the `libpinocchio` and `cmeel-eigen`
wheels (build requirements in pyproject.toml). Both are optional: without a compiler the
build skips them and `contactlog` runs the same loops in Python (pinocchio's bindings, numpy),
more slowly.
"""

from __future__ import annotations

import sys
from pathlib import Path

from setuptools import Extension, setup


def _cmeel_include() -> list[str]:
    """The cmeel include directories (pinocchio, boost, Eigen) on this build's sys.path."""
    found: list[str] = []
    for entry in sys.path:
        include = Path(entry) / "cmeel.prefix" / "include"
        for sub in (include, include / "eigen3"):
            if sub.is_dir() and str(sub) not in found:
                found.append(str(sub))
    return found


rigid_body = Extension(
    "contactlog.robot._rigid_body",
    sources=["contactlog/robot/_rigid_body.cpp"],
    depends=["contactlog/_buffer.hpp"],
    include_dirs=_cmeel_include(),
    define_macros=[
        # The same as pinocchio's exported CMake target: boost variants of 25 joint types.
        ("BOOST_MPL_LIMIT_LIST_SIZE", "30"),
        ("BOOST_MPL_LIMIT_VECTOR_SIZE", "30"),
        ("BOOST_MPL_CFG_NO_PREPROCESSED_HEADERS", None),
        ("BOOST_FUSION_INVOKE_MAX_ARITY", "12"),
        ("NDEBUG", None),
    ],
    extra_compile_args=["-std=c++17", "-O2", "-g0", "-Wno-deprecated-declarations"],
    language="c++",
    optional=True,
)

loops = Extension(
    "contactlog.estimators._loops",
    sources=["contactlog/estimators/_loops.c"],
    extra_compile_args=["-O2", "-g0"],
    optional=True,
)


def _plain_cpp(module: str) -> Extension:
    """An optional C++ extension on `_buffer.hpp` alone: `contactlog.x._y` from x/_y.cpp."""
    return Extension(
        module,
        sources=[module.replace(".", "/") + ".cpp"],
        depends=["contactlog/_buffer.hpp"],
        extra_compile_args=["-std=c++17", "-O2", "-g0"],
        language="c++",
        optional=True,
    )


iir = _plain_cpp("contactlog.reconstruct._iir")
foot_terms = _plain_cpp("contactlog.estimators._foot_terms")

setup(ext_modules=[rigid_body, loops, iir, foot_terms])
