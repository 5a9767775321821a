"""Compiled (numba) twins of the field representations for inference and descent: ``fbnt`` (FB-NTFields),
``single`` (NTFields / P-NTFields) and ``common`` (the descent step and clearance guard both use)."""
