"""The paper's case studies (Section V-A … V-E and the extensions) and the speed benchmarks.

Run from the checkout root, one study at a time as ``python -m studies.NAME [--quick] [--out DIR]``
(``--help`` lists each one's options), all of them by ``prbcas reproduce``. Benchmarks:
``python -m studies.benchmarks.NAME``. Shared helpers: :mod:`studies._common` (outputs, writing,
command line, pipeline), :mod:`studies._tables` (the comparison tables), :mod:`studies._links`
(the chord-link extension); :mod:`studies.paper_values` holds the paper's published tables.
"""
