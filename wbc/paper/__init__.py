"""The paper's simplified model and its figures."""
