"""The hoverfmu FMUs: one folder per model, shared plumbing and equations in ``common``."""
