"""The simulated world: scene files, object catalogue, MuJoCo model building, simulation."""
