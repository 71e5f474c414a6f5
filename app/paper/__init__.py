"""The paper reproduction: the four case studies of section 6 as data, headless runs, paper-style figures.

Kept apart from the interactive demo and free of viser: ``cases`` (the setups; built by ``zebra_cases`` and
``planar_case`` from ``case_builder``, ``case_setup`` and ``zebra_geometry``), ``reproduce`` (the
``fi-demo reproduce`` command: CSV, summary and figures) and ``figures`` (matplotlib, imported only when
figures are drawn).
"""
