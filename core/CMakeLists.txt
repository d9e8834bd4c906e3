# Motion representation, data sets, the synthetic corpus (no torch), and
# later the model (libtorch) in its own library so torch headers stay out of
# everything that does not need them.
add_library(umf_core
  src/npy.cpp
  src/tensor_file.cpp
  src/features.cpp
  src/motion_ops.cpp
  src/datasets.cpp
  src/caption_tags.cpp
  src/physics_check.cpp
  src/motion_quality.cpp
  src/wordnet.cpp
  src/choreography/pose_controllers.cpp src/choreography/root_motion.cpp src/choreography/gait.cpp src/choreography/single_actions.cpp src/choreography/captions.cpp src/choreography/single_clips.cpp src/choreography/pair_interactions.cpp src/choreography/group_scenes.cpp src/choreography/corpus_writer.cpp
)
target_include_directories(umf_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(umf_core PUBLIC umf_retarget nlohmann_json::nlohmann_json Threads::Threads)
if(UMF_FUZZ)
  return()  # the fuzz build needs only the torch-free motion libraries
endif()

# The model (libtorch): text encoder, motion VAE, pyramid, P-Flow, S-Flow,
# samplers, model files. Only these translation units include torch.
find_package(Torch REQUIRED)
# Torch's imported targets are directory-scoped; tests and programs link umf_model too.
foreach(t torch torch_cpu torch_library torch_cpu_library c10)
  if(TARGET ${t})
    set_target_properties(${t} PROPERTIES IMPORTED_GLOBAL TRUE)
  endif()
endforeach()
add_library(umf_model
  src/model/model_config.cpp
  src/model/vocabulary.cpp
  src/model/transformer.cpp
  src/model/packed_linear.cpp
  src/model/tensor_parallel_stack.cpp
  src/model/short_sequence_kernels.cpp
  src/model/text_encoder.cpp
  src/model/samplers.cpp
  src/model/pyramid_schedule.cpp
  src/model/motion_vae.cpp
  src/model/flow_denoiser.cpp
  src/model/pflow.cpp
  src/model/sflow.cpp
  src/model/module_weights.cpp
  src/model/model_file.cpp
  src/model/latent_stats.cpp
  src/model/trainer.cpp
  src/model/generator.cpp
  src/model/vae_check.cpp
)
target_include_directories(umf_model PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
# oneDNN (libtorch's own, from Debian's libdnnl-dev) for the packed weights of generation.
find_package(dnnl REQUIRED)
# OpenMP (libgomp, libtorch's own thread pool): the tensor-parallel stack's
# two threads, and at::parallel_for, which without it runs on one thread.
find_package(OpenMP REQUIRED)
target_link_libraries(umf_model PUBLIC umf_core ${TORCH_LIBRARIES} PRIVATE DNNL::dnnl OpenMP::OpenMP_CXX)
# Where `umf generate` finds the embedded default model when no --model is given.
target_compile_definitions(umf_model PRIVATE UMF_DEFAULT_MODEL="${PROJECT_SOURCE_DIR}/samples/models/umf-default.umf")

# The evaluation: the contrastive evaluator, the metrics and the protocol.
add_library(umf_eval
  src/eval/evaluator.cpp
  src/eval/evaluator_train.cpp
  src/eval/metrics.cpp
  src/eval/pair_spacing.cpp
  src/eval/evaluation.cpp
)
target_include_directories(umf_eval PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(umf_eval PUBLIC umf_model umf_core)
target_compile_definitions(umf_eval PRIVATE UMF_DEFAULT_EVALUATOR="${PROJECT_SOURCE_DIR}/samples/models/umf-evaluator.umfe")
