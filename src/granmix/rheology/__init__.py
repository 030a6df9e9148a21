"""Rheology: measures (mu, P, I, Theta), statistics, fits and the paper's closed-form model.

Import from the submodules (``granmix.rheology.model``, ``.measures``, ``.fits``, ``.statistics``).
"""
