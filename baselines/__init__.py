"""The benchmark suite of pps-explore: a client of the public ``pps_explore`` API only."""
