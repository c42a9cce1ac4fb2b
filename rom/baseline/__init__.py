"""The published one-degree-of-freedom valve model: the baseline the modal ROM is compared to."""
