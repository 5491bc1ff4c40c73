"""Metrics: the registry of every scored number (``registry``), the metric functions
(``markers``, ``joints``, ``surface``, ``segmentation``, ``identity``, ``contact``, ``pair``), their per-sequence
reductions (``reductions``) and the scorer that loops over the registry (``score``)."""
