"""Controllers: the interface (Measurement, Reference, Command), the design model, the laws."""
