"""The shared core: config schemas and validation, registries, declarations, random streams,
statistics. Imports no component, no run machinery and no report."""
