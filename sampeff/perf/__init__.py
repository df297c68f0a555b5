"""The performance wing: ``sampeff bench`` (:mod:`.bench`) and ``sampeff tradeoff``.

:mod:`.tradeoff` measures the cheaper ways to the scores against exact float64.
Timings live here and only here; the tests never assert a wall time.
"""
