"""The paper reproduction: the four case studies of section 6 as data, headless runs, paper-style figures.

Kept apart from the interactive demo and free of viser: ``cases`` (the setups), ``reproduce`` (the
``fi-demo reproduce`` command: CSV, summary and figures) and ``figures`` (matplotlib, imported only when
figures are drawn).
"""
