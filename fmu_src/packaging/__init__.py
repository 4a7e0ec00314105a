"""The build of the FMUs (``build_fmu.py`` is its command line), driven by what each slave declares.

    slaves.py             the FMUs (fmu_src.SLAVES) and their slave classes in the build process; --set
    sources.py            the bundled Python sources: traced, renamed per source hash, staged, described
    binary.py             compiling our FMI binary from fmu_src/c/ (or pythonfmu's as the fallback)
    python_config.py      resources/fmu_python.cfg: the Python the FMU uses
    model_description.py  modelDescription.xml from pythonfmu's, with units, bounds and ModelStructure
    cross_check.py        the FMI Cross-Check files (<Name>_in.csv, _ref.csv, _ref.opt)
    ssp.py                SSP 1.0 system structures of FMUs built together
    build.py              one FMU into one .fmu; the set the command line builds

Import it from the repository's root: ``from fmu_src.packaging import build``.
"""
