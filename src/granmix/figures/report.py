"""All figures of one or several sweeps in one call: :func:`write_figures`."""

from __future__ import annotations

import warnings
from collections.abc import Mapping
from pathlib import Path

from granmix.core.errors import GranmixError
from granmix.figures.curves import fitted_params, plot_mu_phi_of_I
from granmix.figures.parity import plot_parity
from granmix.figures.scaling import plot_mu_prediction, plot_scaling
from granmix.figures.style import FORMATS, reference_params, save, series_of
from granmix.materials.mixture import Mixture
from granmix.rheology.model import SCALING_EXPONENT, RheologyParams
from granmix.rheology.quality import flagged
from granmix.rheology.scaling_fits import fit_rheology, table_labels

#: File stems written by :func:`write_figures`, and what each shows.
FIGURES = {
    "mu_phi_of_I": "mu(I) and phi(I): data, fits, paper's curves (paper Figs. 2-5 a, b)",
    "parity_paper_model": "paper's closed-form model vs DEM, 95 % band (Figs. 2-5 c, d)",
    "parity_fit": "the sweep's own fit vs DEM, 95 % band",
    "scaling_kim_kamrin": "mu Theta^(1/6) vs I with eq. (34) (Figs. 6, 9a)",
    "scaling_modified": "mu Theta^(1/6) / phi^2 vs I with eq. (35) (Figs. 7, 9b)",
    "mu_prediction": "mu from (I, Theta, phi) by eq. (35) vs DEM, 5 and 15 % lines (Fig. 8)",
}


def _fit_each(table, labels, *, label_column, mu_column, p) -> dict[str, dict]:
    """Fit each label's rows; a sweep that cannot be fitted (too few points, a fit that does
    not converge) is drawn without fit lines, with a warning, instead of stopping the rest."""
    _, row_labels = table_labels(table, label_column)
    trusted = ~flagged(table)  # runs with warnings are drawn grey, not fitted
    fits = {}
    for lab in labels:
        try:
            fit = fit_rheology(table[(row_labels == lab) & trusted], mu_column=mu_column, p=p)
        except GranmixError as exc:
            warnings.warn(f"{lab}: not fitted, drawn without fit ({exc})", stacklevel=3)
            continue
        if fit.get("mu1") is None or fit.get("phic") is None:  # a law the data do not give
            warnings.warn(f"{lab}: not fitted, drawn without fit ({'; '.join(fit['notes'])})",
                          stacklevel=3)
            continue
        fits[lab] = fit
    return fits


def fits_by_label(fits: Mapping, labels: list[str]) -> dict:
    """label -> fit dict. A single sweep takes a bare fit dict, or the only entry of a
    one-entry mapping whatever its key; otherwise the keys must be the labels."""
    if len(labels) == 1 and "mu1" in fits:
        return {labels[0]: fits}
    if len(labels) == 1 and len(fits) == 1:
        return {labels[0]: next(iter(fits.values()))}
    return dict(fits)


def write_figures(table, fits: Mapping[str, Mapping] | None, out_dir, formats=FORMATS, *,
                  references: Mapping[str, Mixture | RheologyParams] | None = None,
                  label_column: str | None = None, mu_column: str = "mu",
                  p: float = SCALING_EXPONENT) -> list[Path]:
    """Draw every figure of :data:`FIGURES` and write them under ``out_dir``.

    Parameters
    ----------
    table : pandas.DataFrame
        Results table: columns ``I``, ``mu`` (or ``mu_column``), ``phi``, optionally ``Theta``
        (needed by the scaling figures, skipped without it) and ``<name>_stderr`` columns
        (error bars); sweeps drawn together are told apart by ``label_column`` (default: the
        ``label`` column, else ``mixture``, else one sweep).
    fits : mapping label -> fit dict, or None
        The ``fit.json`` content of each label (:func:`granmix.rheology.scaling_fits.
        fit_rheology`); a single sweep's fit dict is accepted as is. None: fitted here (a
        sweep that cannot be fitted is drawn without fit lines, with a warning).
    out_dir : path
        Created if missing.
    formats : tuple of {"png", "pdf"}
    references : mapping label -> Mixture or RheologyParams, optional
        The mixture of each sweep, for the paper's curves (default: monodisperse, eqs. 10-15).
    p : float
        Temperature exponent of the scaling figures (paper: 1/6).

    Returns
    -------
    list of Path, in the order of :data:`FIGURES` and ``formats``.
    """
    series = series_of(table, label_column=label_column, mu_column=mu_column)
    labels = [s.label for s in series]
    if fits is None:
        fits = _fit_each(table, labels, label_column=label_column, mu_column=mu_column, p=p)
    else:
        fits = fits_by_label(fits, labels)
    refs = reference_params(references, labels)
    out_dir = Path(out_dir)
    paths: list[Path] = []

    def emit(name, fig):
        paths.extend(save(fig, out_dir, name, formats))

    emit("mu_phi_of_I", plot_mu_phi_of_I(series, fits, refs))
    emit("parity_paper_model",
         plot_parity(series, {k: v[0] for k, v in refs.items()}, "paper model"))
    emit("parity_fit",
         plot_parity(series, {k: fitted_params(fits.get(k)) for k in labels}, "fit"))
    if any(s.Theta is not None for s in series):
        emit("scaling_kim_kamrin", plot_scaling(series, fits, law="kim_kamrin", p=p))
        emit("scaling_modified", plot_scaling(series, fits, law="modified", p=p))
        emit("mu_prediction", plot_mu_prediction(series, p=p))
    return paths
