"""Evaluation: metrics, scenario runs and reports (tables, trajectory figures)."""
