"""The study: the experiments E1-E20, their figures and the report that ``reproduce`` writes."""
