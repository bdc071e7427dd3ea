# pcl_common is public because the named adapter header perception/pcl_convert.hpp includes PCL's point
# types; every other PCL/OpenCV header stays inside src/perception/*.cpp.
naograsp_module(NAME perception
  PUBLIC_DEPS naograsp_core pcl_common
  PRIVATE_DEPS pcl_io pcl_filters pcl_segmentation pcl_search pcl_kdtree pcl_sample_consensus
               opencv_core opencv_imgproc ZLIB::ZLIB nlohmann_json::nlohmann_json)
# The pipeline's inner loops take square roots of values that are never negative; without errno handling
# the compiler can vectorise them (measured in bench/perception_bench).
target_compile_options(naograsp_perception PRIVATE -fno-math-errno)
# The crease test's row kernels (boundaries.cpp) select between values instead of branching; the compiler
# vectorises such selects only when it may assume floating-point operations do not trap. The results are
# the same IEEE values (bench/perception_bench, and the learn-set targets are unchanged).
set_source_files_properties(boundaries.cpp PROPERTIES COMPILE_OPTIONS -fno-trapping-math)
