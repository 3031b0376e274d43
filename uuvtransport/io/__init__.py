"""The MCAP log: schema, writer, recorder and reader. Only this layer touches MCAP."""
