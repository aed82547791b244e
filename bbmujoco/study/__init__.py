"""The study: the experiments E1-E15, their figures and the report that ``reproduce`` writes."""
