# The peers: baselines measured beside our code (OMPL's planners on our scenarios and checkers). Not part
# of the library proper: apps, tests and benchmarks link it; no module depends on it.
naograsp_module(NAME peers PUBLIC_DEPS naograsp_core naograsp_planning PRIVATE_DEPS naograsp_peer_deps)
