"""Speed benchmarks, each run as ``python -m studies.benchmarks.NAME [--quick] [--out DIR]`` from the
checkout root (:mod:`studies.benchmarks._bench` holds what they share). Not part of the test suite.
"""
