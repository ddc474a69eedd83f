"""Large-view visual servoing with dynamic sets of SIFT features.

The core: the paper's mathematics and the servo loop. It knows no concrete backend;
simulators, extractors, estimators and strategies are plugins (see :mod:`framework.hookspecs`).
"""

from framework.hookspecs import hookimpl

__all__ = ["hookimpl"]
__version__ = "0.1.0"
