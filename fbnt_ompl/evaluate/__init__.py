"""Evaluating a trained field: success by range, failure kinds, T against FMM (reports and diagnoses)."""
