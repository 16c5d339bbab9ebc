"""Headless experiment runners of the paper's section 4."""
