"""The embedded DSL: traced values, vectors, functions and program declarations."""
