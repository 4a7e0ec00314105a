"""cms-ancf-fmu studies: what measures, sweeps, draws and writes the documentation, over the library
``ancf_model`` (which never imports this package). Run from a checkout: ``python -m ancf_studies``.

    runs, errors, references   one run of a mechanism, the error measures, the converged references
    work_precision/            the work-precision study (error against CPU time, the exudyn peer, the FMUs)
    stability/                 where each method fails (docs/stability.md)
    figures                    the paper's Figs. 4-11 and the table (docs/figures)
    selection_gen              the measured rows of model selection and the FMUs' selection table
    cosim/                     co-simulation studies (linearised loop, stability map, other masters, charts)
    peers/                     the exudyn peer (optional: pip install -e ".[peers]")
    fmus                       our FMUs, built by build_fmu.py in a subprocess
    provenance                 the command, commit and machine every generated page names
"""
