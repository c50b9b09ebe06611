"""The vehicle's power: the LiPo pack (``pack``: its data) and its discharge (``battery``)."""
