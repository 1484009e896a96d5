"""Sweeps: scenarios x variants x seeds, each cell one headless run, on Dask distributed.

``swarm-nf sweep SPEC --out DIR`` runs the cells (:mod:`.run`, on :mod:`.engine`), resumably
(:mod:`.store`); ``swarm-nf sweep report DIR`` writes the tables and figures (:mod:`.report`).
Only :mod:`.engine` needs the ``sweep`` extra. docs/sweeps.md describes it all.
"""
