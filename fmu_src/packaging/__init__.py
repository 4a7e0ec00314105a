"""The build of the FMUs (``build_fmu.py`` is its command line), driven by what each slave declares.

    slaves.py             the FMUs (fmu_src.SLAVES) and their slave classes in the build process; --set
    sources.py            the bundled Python sources: traced, renamed per source hash, staged
    binary.py             compiling the C core and linking the native entries into the FMU's binary
    model_table.py        resources/model.bin: the variables and start values for the core
    prebuilt.py           resources/plan.bin: the plan of the start values, from the FMU's own builder
    model_description.py  modelDescription.xml from the declarations
    documentation.py      documentation/index.html
    cross_check.py        the FMI Cross-Check files (<Name>_in.csv, _ref.csv, _ref.opt)
    ssp.py                SSP 1.0 system structures of FMUs built together
    build.py              one FMU into one .fmu; the set the command line builds

Import it from the repository's root: ``from fmu_src.packaging import build``.
"""
