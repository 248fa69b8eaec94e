"""Sweeps: many runs of one scenario with some of its keys (and the disturbance seed) varied.

A sweep file (:mod:`stack.sweep.spec`) names a base scenario and axes; :mod:`stack.sweep.expand` turns it into
runs, each an ordinary scenario dict plus a seed with a stable key; :mod:`stack.sweep.execute` runs them on any
``concurrent.futures`` executor (:mod:`stack.sweep.executors`) and streams records to a JSON-lines file
(:mod:`stack.sweep.store`); :mod:`stack.sweep.table`, :mod:`stack.sweep.report` and :mod:`stack.sweep.plots` read
those records back. Only :mod:`stack.sweep.cli` prints, knows about folders or exits.
"""
