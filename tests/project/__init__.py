"""Repository-level checks: README, docs links, install, environment, notebooks, benchmarks."""
