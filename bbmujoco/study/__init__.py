"""The study: the experiments E1-E14, their figures and the report that ``reproduce`` writes."""
