"""Co-simulation studies of the speed loops (the master, slaves and loops are the library's,
``ancf_model.cosim``):

    linear    the sampled loop around the linearised plant: closed-loop eigenvalues, growth rates
    study     the stability map: steps x schemes x gains against the monolithic loop, with the theory
    others    the same loop run by fmpy's SSP runner and by libcosim (libcosimpy): verification
    plots     the charts of a loop run
    command   the ``cosim`` command (one loop run: CSV and chart)
    report    the ``cosim-report`` command: every number and chart of docs/cosimulation.md
    laws      the ``cosim-laws`` command: the controller laws tried against the undamped slider-crank
"""
