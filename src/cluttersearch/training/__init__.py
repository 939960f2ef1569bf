"""Offline tools of the completion network, kept out of the run-time package: synthesising its
data (`data`, `scenes`), the network itself in PyTorch (`model`), training (`train`),
evaluation (`evaluate`) and shipping trained weights into `cluttersearch/completion/weights`
(`ship`). Nothing a running agent imports comes from here (tests/test_layers.py)."""
