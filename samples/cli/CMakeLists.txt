# The `umf` command line: a thin shell over the libraries.
add_executable(umf
  main.cpp
  cmd_data.cpp
  cmd_data_synth.cpp
  cmd_data_check.cpp
  progress_bar.cpp
  cmd_data_bvh.cpp
  cmd_train.cpp
  cmd_generate.cpp
  cmd_model.cpp
  cmd_bench.cpp
  cmd_export.cpp
  cmd_bench_export.cpp
  cmd_bench_apart.cpp
  cmd_eval.cpp
  cmd_evaluator.cpp
)
target_link_libraries(umf PRIVATE umf_eval umf_model umf_core umf_retarget CLI11::CLI11)
