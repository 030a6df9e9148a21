"""granmix: rheology of granular mixtures.

The chain of the reference paper (Breard, Fullard & Dufek): a DEM engine for sheared mixtures,
coarse graining with the Lucy kernel, mu(I) and phi(I) fits, and the paper's closed-form mixture
model. Data flow one way: materials -> setup -> engine -> snapshots -> cg -> rheology -> figures.
"""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("granmix")
except PackageNotFoundError:  # running from a source tree without installation
    __version__ = "0.0.0+unknown"

__all__ = ["__version__"]
