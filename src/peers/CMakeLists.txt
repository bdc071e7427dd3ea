# The peers: baselines measured beside our code (OMPL's planners on our scenarios and checkers, the stock PCL
# tutorial pipeline). Not part of the library proper: apps, tests and benchmarks link it; no module depends on it.
naograsp_module(NAME peers PUBLIC_DEPS naograsp_core naograsp_planning naograsp_perception
                PRIVATE_DEPS naograsp_peer_deps pcl_common pcl_io pcl_filters pcl_segmentation pcl_search pcl_kdtree
                             pcl_sample_consensus)
