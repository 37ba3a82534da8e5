"""contactlog: when was each foot on the ground, and how good is my contact estimator?"""

from __future__ import annotations

__version__ = "0.1.0"

__all__ = ["__version__"]
