"""sumo-ipl: a SUMO co-simulation of intention-aware driving (Chen, Hsu, Lee, WAFR 2018).

The package's floors and what each part holds: docs/architecture.md."""
