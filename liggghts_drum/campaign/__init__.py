"""Reproduce a paper: plan its points with adequate models, run them, keep their results, decide its claims.

Modules: :mod:`.store` (committed results: publish, read, the done rule), :mod:`.adequacy`
(claim tolerances, study evidence, the cheapest adequate model), :mod:`.planned` (a planned point
and its predicted cost, shared with the slip map), :mod:`.reproduce` (the ``reproduce`` command and
its :class:`~.reproduce.Campaign`: plan, run, publish, decide), :mod:`.report` (one page per paper figure).
"""
