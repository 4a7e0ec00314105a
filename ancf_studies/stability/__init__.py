"""Where each method fails: the failure studies of ``docs/stability.md``, each failure detected and reported
with a reason.

1. Explicit methods (``explicit_limit``, ``explicit_study``): the largest stable fixed step of the scipy
   explicit methods (RK45, DOP853) and of the central-difference scheme, on the cantilever beam against the
   element length and the number of modes, compared with the estimate 2/omega_max from the largest
   eigenfrequency of the linearised system (``omega_max``) and with each method's own constant: the extent
   of its stability region along the imaginary axis (``imaginary_stability_limit``, from scipy's tableaux).
2. Generalised-alpha (``ga_spectral_radius``, ``ga_decay``, ``ga_step_study``): rho_inf = 1 against
   rho_inf < 1 at steps far beyond the axial periods: the spectral radius of one step (theory, and measured
   on the beam's unresolved axial vibration), and the slider-crank at large steps (which fail, and why).
3. Strain (``spin_strain_study``, ``elastica``, ``large_deformation_study``): the average-strain Model B
   against the full nonlinear strain (Model D) as the spin speed, and with it the axial strain, grows; the
   pinned frame (A, E) and the other formulations against the exact elastica as one element deforms more and
   more. ``crossings`` finds the load or speed at which an error passes 1 % and 10 %.
4. Too few modes and elements (``coarse_mesh_records``, ``chord_strain_diagnostic``): the error on the
   coarsest meshes (from the selection rows) and why Model B with one rod element fails.

A failure is a record with ``status`` other than "ok" and a ``reason`` (the integrator's message, "unstable:
energy grew ... ", "model error ... "). ``runner.run_all`` runs everything and ``page.write_docs`` writes
docs/stability.md and the PNGs in docs/stability/ (``python -m ancf_studies stability``).

One idea per module: ``explicit`` (1), ``alpha`` (2), ``strain`` (3), ``coarse`` (4), ``runner`` (all of
them, and the command line), ``page`` (the page) over ``methods`` (its sections 1, 2) and ``models``
(sections 3, 4 and the failures).
"""
from .alpha import (Oscillator, axial_bar, ga_amplification_matrix, ga_decay, ga_spectral_radius,
                    ga_step_study)
from .coarse import chord_strain_diagnostic, coarse_mesh_records, spectrum
from .explicit import (EXPLICIT_METHODS, adaptive_step_check, amplification, explicit_limit, explicit_run,
                       explicit_study, imaginary_stability_limit, linearised, omega_max)
from .page import write_docs
from .runner import run_all
from .strain import SPIN_MODELS, crossings, elastica, large_deformation_study, spin_strain_study, static_tip

__all__ = ["Oscillator", "axial_bar", "ga_amplification_matrix", "ga_decay", "ga_spectral_radius", "ga_step_study",
           "chord_strain_diagnostic", "coarse_mesh_records", "spectrum", "EXPLICIT_METHODS", "adaptive_step_check",
           "amplification", "explicit_limit", "explicit_run", "explicit_study", "imaginary_stability_limit",
           "linearised", "omega_max", "write_docs", "run_all", "SPIN_MODELS", "crossings", "elastica",
           "large_deformation_study", "spin_strain_study", "static_tip"]
