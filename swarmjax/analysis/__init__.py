"""Analysis of finished runs: summaries, checks, reports and figures."""
