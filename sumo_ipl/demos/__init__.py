"""The demonstration pipeline: synthetic demonstrations collected in the co-simulation, their schema, the
expert, training of the GP and tables, the checks written down before training, and prediction log-loss."""
