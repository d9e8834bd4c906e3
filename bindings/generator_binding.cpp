// umf.Generator and umf.CancelToken: generation runs without the GIL so other
// Python threads (Blender's UI, a progress poller) keep running; the GIL is
// taken back only to call the Python progress callback.
#include <atomic>
#include <memory>
#include <mutex>
#include <optional>
#include <thread>

#include <pybind11/functional.h>
#include <pybind11/stl.h>

#include "bindings.h"
#include "umf/error.h"
#include "umf/generator.h"

namespace umf::python {

namespace {

// A flag another thread sets to stop a running generate().
struct CancelToken {
  std::atomic<bool> flag{false};
};

struct PyGenerator {
  std::unique_ptr<Generator> generator;
  std::string path;
  std::mutex busy;  // the core allows one generate() at a time per Generator
};

std::unique_ptr<PyGenerator> load(const std::optional<std::string>& model_path) {
  auto g = std::make_unique<PyGenerator>();
  g->path = model_path && !model_path->empty() ? *model_path : default_model_path();
  py::gil_scoped_release release;
  g->generator = Generator::load(g->path);
  return g;
}

py::dict info(const PyGenerator& g) {
  const ModelInfo i = g.generator->info();
  py::dict d;
  d["name"] = i.name;
  d["path"] = g.path;
  d["fps"] = i.fps;
  d["min_seconds"] = i.min_seconds;
  d["max_seconds"] = i.max_seconds;
  d["max_agents"] = i.max_agents;
  d["parameters"] = i.parameters;
  d["description"] = i.description;
  return d;
}

std::pair<int, int> step_pair(const py::object& steps) {
  auto seq = steps.cast<std::vector<int>>();
  if (seq.size() != 2) throw InvalidArgument("pflow_steps must be a pair (low, high)");
  return {seq[0], seq[1]};
}

Scene generate(PyGenerator& g, const std::string& prompt, int agents, float seconds, uint64_t seed,
               const py::object& pflow_steps, int sflow_steps, float guidance, float sflow_guidance, int threads,
               const py::object& progress, CancelToken* cancel, bool keep_apart, bool solve_skeleton,
               const std::string& precision, float sflow_guided_until) {
  GenerateParams p = default_generate_params();
  p.prompt = prompt;
  p.agents = agents;
  p.seconds = seconds;
  p.seed = seed;
  std::tie(p.pflow_low_steps, p.pflow_high_steps) = step_pair(pflow_steps);
  p.sflow_steps = sflow_steps;
  p.guidance = guidance;
  p.sflow_guidance = sflow_guidance;
  p.sflow_guided_until = sflow_guided_until;
  p.keep_apart = keep_apart;
  p.solve_skeleton = solve_skeleton;
  if (precision != "fp32" && precision != "bf16")
    throw InvalidArgument("precision must be 'fp32' or 'bf16', got '" + precision + "'");
  p.bf16 = precision == "bf16";
  if (threads < 0) throw InvalidArgument("threads must be >= 0 (0: all cores)");
  // Inside Blender torch would otherwise run on one thread: always say how many.
  p.threads = threads > 0 ? threads : std::max(1u, std::thread::hardware_concurrency());
  if (cancel && cancel->flag.load()) throw Cancelled();

  // The core checks one flag; the token and the Python callback both feed it.
  std::atomic<bool> stop{false};
  p.cancel = &stop;
  std::optional<py::error_already_set> callback_error;
  const bool has_callback = !progress.is_none();
  p.progress = [&](float fraction, const std::string& stage) {
    if (cancel && cancel->flag.load()) stop = true;
    if (!has_callback || stop) return;
    py::gil_scoped_acquire gil;
    try {
      py::object result = progress(fraction, stage);
      if (result.ptr() == Py_False) stop = true;
    } catch (py::error_already_set& e) {
      callback_error.emplace(std::move(e));
      stop = true;
    }
  };
  try {
    py::gil_scoped_release release;
    std::lock_guard<std::mutex> lock(g.busy);
    return g.generator->generate(p);
  } catch (const Cancelled& e) {
    if (!callback_error) throw;
    // Cancelled, with the callback's own exception as its cause.
    py::raise_from(*callback_error, cancelled_exception_type().ptr(), e.what());
    throw py::error_already_set();
  }
}

}  // namespace

void bind_generator(py::module_& m) {
  const GenerateParams kDefaults = default_generate_params();
  py::class_<CancelToken>(m, "CancelToken", "Set from any thread to stop a running Generator.generate().")
      .def(py::init<>())
      .def("cancel", [](CancelToken& t) { t.flag = true; }, "Stop the running generate() at its next step.")
      .def("reset", [](CancelToken& t) { t.flag = false; }, "Clear the flag for reuse.")
      .def_property_readonly("cancelled", [](const CancelToken& t) { return t.flag.load(); }, "Whether cancel() was called.");

  py::class_<PyGenerator>(m, "Generator", "A loaded model: prompt + number of people in, a Scene out.")
      .def(py::init(&load), py::arg("model_path") = py::none(),
           "Loads a model file (None: default_model_path()); DataError for a missing or bad file.")
      .def("info", &info, "name, path, fps, min_seconds, max_seconds, max_agents, parameters, description.")
      .def_readonly("model_path", &PyGenerator::path, "The model file this generator loaded.")
      .def("unknown_words", [](const PyGenerator& g, const std::string& prompt) { return g.generator->unknown_words(prompt); },
           "Words of the prompt the model does not know.", py::arg("prompt"))
      .def("generate", &generate,
           "A Scene for the prompt. Releases the GIL while working; threads=0 uses every core. progress(fraction,\n"
           "stage) is called with increasing fractions; returning False or raising cancels (umf.Cancelled).\n"
           "keep_apart=False keeps the model's placement where people overlap; solve_skeleton=False returns the\n"
           "decoder's joints instead of their bone-length-true solve with planted feet. precision='bf16' runs the\n"
           "matrix products in bfloat16 (faster on CPUs with avx512_bf16; the motion differs by rounding).\n"
           "guidance is P-Flow's classifier-free guidance scale (the first person), sflow_guidance S-Flow's (every\n"
           "further person). S-Flow evaluates both guidance branches before sflow_guided_until of its path, in\n"
           "(0, 1], and reuses their last difference after it (1: at every step, slower).",
           py::arg("prompt"), py::arg("agents") = 1, py::arg("seconds") = 6.0f,
           py::arg("seed") = 0, py::arg("pflow_steps") = py::make_tuple(45, 5), py::arg("sflow_steps") = 10,
           py::arg("guidance") = kDefaults.guidance, py::arg("sflow_guidance") = kDefaults.sflow_guidance,
           py::arg("threads") = 0, py::arg("progress") = py::none(),
           py::arg("cancel") = py::none(), py::arg("keep_apart") = true, py::arg("solve_skeleton") = true,
           py::arg("precision") = "fp32", py::arg("sflow_guided_until") = kDefaults.sflow_guided_until);
}

}  // namespace umf::python
