"""The four studies' claims against dqnlab's results: the claims file (``schema``), the metrics that measure a
claim on a run folder (``metrics``), the grids they need (``run``) and the table of verdicts (``table``)."""

from dqnlab.studies.schema import ClaimsFile, load_claims

__all__ = ["ClaimsFile", "load_claims"]
