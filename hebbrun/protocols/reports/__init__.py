"""The built-in protocols' own report parts (:class:`~hebbrun.protocols.base.ProtocolReport`),
named by each protocol's ``report`` and imported only when a report is built: a run never
loads them (``hebbrun.core.registry.load_all`` imports this package's ``__init__`` only)."""
