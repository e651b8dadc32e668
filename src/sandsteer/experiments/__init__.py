"""Physical trials (SPEC §8): log ingestion, scoring with the simulation's metrics, grouping,
overlay with simulations, and calibration of the uncertain model numbers."""
