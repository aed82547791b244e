"""The study: the experiments E1-E19, their figures and the report that ``reproduce`` writes."""
