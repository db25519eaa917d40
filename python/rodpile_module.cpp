// rodpile's Python binding (module rodpile._rodpile; python/rodpile/__init__.py is the public
// face). It wraps the library's own layers and adds no physics: configurations go through the
// CLI's validation (config/), runs through protocol::Job (the same stages, files, locks and
// checkpoints as `rodpile run`), files through io/ and run/, observables through analysis/.
//
// Arrays: a State's per-rod arrays are read-only numpy views of its memory, kept alive by the
// array (a capsule holds the State, or the engine it belongs to); derived arrays (axes, angular
// velocities) and every contact array are fresh copies.
#include <pybind11/functional.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <atomic>
#include <cmath>
#include <csignal>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "analysis/frame_analysis.hpp"
#include "analysis/orientation.hpp"
#include "analysis/outside.hpp"
#include "analysis/report.hpp"
#include "config/config.hpp"
#include "core/version.hpp"
#include "engine/simulation.hpp"
#include "io/atomic_file.hpp"
#include "io/checkpoint.hpp"
#include "io/contacts_dump.hpp"
#include "io/dir_lock.hpp"
#include "io/dump.hpp"
#include "io/text_io.hpp"
#include "protocol/runner.hpp"
#include "run/run_dir.hpp"

namespace py = pybind11;
using namespace pybind11::literals;
using nlohmann::json;

namespace rodpile::python {
namespace {

static_assert(sizeof(Vec3) == 3 * sizeof(double), "Vec3 must be three packed doubles for numpy views");
static_assert(sizeof(Quat) == 4 * sizeof(double), "Quat must be four packed doubles for numpy views");
static_assert(sizeof(std::array<int, 3>) == 3 * sizeof(int), "image counters must be packed");

py::object from_json(const json& j) { return py::module_::import("json").attr("loads")(j.dump()); }
json to_json_value(const py::handle& o) {
  return json::parse(py::module_::import("json").attr("dumps")(o).cast<std::string>());
}

/// A state shared with whatever owns its memory (a file's State, or a running engine).
struct PyState {
  std::shared_ptr<const State> s;
  bool live = false;  ///< a view of a Job's engine: refreshed by the next Job.state()
};

/// A read-only numpy view of `n` rows of `cols` elements of T at `data`, keeping `keep` alive.
template <class T>
py::array view(const std::shared_ptr<const State>& keep, const T* data, std::size_t n, std::size_t cols) {
  auto* holder = new std::shared_ptr<const State>(keep);
  py::capsule base(holder, [](void* p) { delete static_cast<std::shared_ptr<const State>*>(p); });
  static const T empty[4] = {};
  std::vector<py::ssize_t> shape{static_cast<py::ssize_t>(n)};
  std::vector<py::ssize_t> strides{static_cast<py::ssize_t>(cols * sizeof(T))};
  if (cols > 1) {
    shape.push_back(static_cast<py::ssize_t>(cols));
    strides.push_back(sizeof(T));
  }
  py::array a(py::dtype::of<T>(), shape, strides, n ? data : empty, base);
  a.attr("setflags")("write"_a = false);
  return a;
}

py::array vec3_copy(const std::vector<Vec3>& v) {
  py::array_t<double> a({static_cast<py::ssize_t>(v.size()), py::ssize_t{3}});
  auto m = a.mutable_unchecked<2>();
  for (std::size_t i = 0; i < v.size(); ++i)
    for (int k = 0; k < 3; ++k) m(static_cast<py::ssize_t>(i), k) = v[i][k];
  return a;
}

py::dict box_dict(const Box& b) {
  return py::dict("lo"_a = py::make_tuple(b.lo.x, b.lo.y, b.lo.z),
                  "hi"_a = py::make_tuple(b.hi.x, b.hi.y, b.hi.z),
                  "periodic"_a = py::make_tuple(b.periodic[0], b.periodic[1], b.periodic[2]));
}

/// The contacts of one moment, shared with the arrays made from them.
struct PyContacts {
  std::shared_ptr<const ContactList> c;
  std::int64_t step = 0;
  double time = 0;
  Box box;
};

template <class F>
py::array column(const ContactList& c, F get) {
  using T = decltype(get(c.front()));
  py::array_t<T> a(static_cast<py::ssize_t>(c.size()));
  auto m = a.template mutable_unchecked<1>();
  for (std::size_t i = 0; i < c.size(); ++i) m(static_cast<py::ssize_t>(i)) = get(c[i]);
  return a;
}
template <class F>
py::array column3(const ContactList& c, F get) {
  std::vector<Vec3> v(c.size());
  for (std::size_t i = 0; i < c.size(); ++i) v[i] = get(c[i]);
  return vec3_copy(v);
}

py::dict contacts_dict(const PyContacts& pc) {
  const ContactList& c = *pc.c;
  py::dict d;
  d["id_i"] = column(c, [](const ContactRecord& r) { return r.id_i; });
  d["id_j"] = column(c, [](const ContactRecord& r) { return r.id_j; });
  d["floor"] = column(c, [](const ContactRecord& r) { return is_floor_contact(r); });
  // The wall's id for wall contacts (0: the floor, k: the k-th [[walls]] table), -1 for rod-rod.
  d["wall"] = column(c, [](const ContactRecord& r) {
    return static_cast<std::int32_t>(is_wall_contact(r) ? contact_wall_id(r) : -1);
  });
  d["cap"] = column(c, [](const ContactRecord& r) { return static_cast<std::int32_t>(r.cap); });
  d["point"] = column3(c, [](const ContactRecord& r) { return r.point; });
  d["normal"] = column3(c, [](const ContactRecord& r) { return r.normal; });
  d["overlap"] = column(c, [](const ContactRecord& r) { return r.overlap; });
  d["s_i"] = column(c, [](const ContactRecord& r) { return r.s_i; });
  d["s_j"] = column(c, [](const ContactRecord& r) { return r.s_j; });
  d["fn"] = column3(c, [](const ContactRecord& r) { return r.fn; });
  d["ft"] = column3(c, [](const ContactRecord& r) { return r.ft; });
  d["xi"] = column3(c, [](const ContactRecord& r) { return r.xi; });
  // f_n > 0 pushes i away from j along the normal; a clipped or opening contact has f_n <= 0.
  d["f_n"] = column(c, [](const ContactRecord& r) { return dot(r.fn, r.normal); });
  d["f_t"] = column(c, [](const ContactRecord& r) { return norm(r.ft); });
  d["sliding"] = column(c, [](const ContactRecord& r) { return r.sliding; });
  d["spring_cap"] = column(c, [](const ContactRecord& r) { return r.spring_cap; });
  d["opening"] = column(c, [](const ContactRecord& r) { return r.opening; });
  d["slip"] = column(c, [](const ContactRecord& r) { return r.slip; });
  d["end_i"] = column(c, [](const ContactRecord& r) { return r.end_i; });
  d["end_j"] = column(c, [](const ContactRecord& r) { return r.end_j; });
  // The paper's side/end split (Fig. 7): 0 side-side, 1 one end, 2 end-end; wall contacts -1.
  d["kind"] = column(c, [](const ContactRecord& r) {
    return static_cast<std::int8_t>(r.id_j < 0 ? -1 : static_cast<int>(r.end_i) + static_cast<int>(r.end_j));
  });
  return d;
}

py::dict profile_dict(const analysis::Profile& p) {
  py::dict d;
  const auto& ax = p.axis();
  std::vector<double> lo, hi, mid;
  for (int k = 0; k < ax.n; ++k) {
    lo.push_back(ax.edge(k));
    hi.push_back(ax.edge(k + 1));
    mid.push_back(ax.centre(k));
  }
  d[py::str(ax.name)] = py::array_t<double>(py::cast(mid));
  d[py::str(ax.name + "_lo")] = py::array_t<double>(py::cast(lo));
  d[py::str(ax.name + "_hi")] = py::array_t<double>(py::cast(hi));
  py::dict units;
  units[py::str(ax.name)] = ax.unit;
  for (std::size_t c = 0; c < p.columns().size(); ++c) {
    const auto& col = p.columns()[c];
    std::vector<double> v, n;
    for (int k = 0; k < ax.n; ++k) {
      v.push_back(p.value(static_cast<int>(c), k));
      n.push_back(p.count(static_cast<int>(c), k));
    }
    d[py::str(col.name)] = py::array_t<double>(py::cast(v));
    d[py::str(col.name + "_count")] = py::array_t<double>(py::cast(n));
    units[py::str(col.name)] = col.unit;
  }
  d["units"] = units;
  return d;
}

py::dict orientation_dict(const analysis::OrientationStats& o) {
  std::vector<double> lo, hi, dens;
  for (int k = 0; k < o.n_bins; ++k) {
    lo.push_back(static_cast<double>(k) / o.n_bins);
    hi.push_back(static_cast<double>(k + 1) / o.n_bins);
    dens.push_back(o.density(k));
  }
  return py::dict(
      "abs_cos_lo"_a = py::array_t<double>(py::cast(lo)), "abs_cos_hi"_a = py::array_t<double>(py::cast(hi)),
      "density"_a = py::array_t<double>(py::cast(dens)), "counts"_a = py::array_t<double>(py::cast(o.counts)),
      "n"_a = o.n, "order_parameter"_a = o.order_parameter(),
      "order_parameter_error"_a = o.order_parameter_error(), "mean_cos2"_a = o.mean_cos2());
}

/// An (N, 3) float array from Python, checked: shape, finite values.
std::vector<Vec3> vec3_in(const py::handle& o, std::size_t n, const char* what) {
  const auto a = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(o);
  if (!a || a.ndim() != 2 || a.shape(1) != 3 || static_cast<std::size_t>(a.shape(0)) != n)
    throw InputError(std::string(what) + ": expected an array of shape (" + std::to_string(n) + ", 3)");
  std::vector<Vec3> v(n);
  const auto r = a.unchecked<2>();
  for (std::size_t i = 0; i < n; ++i)
    for (int k = 0; k < 3; ++k) {
      const double x = r(static_cast<py::ssize_t>(i), k);
      if (!std::isfinite(x))
        throw InputError(std::string(what) + "[" + std::to_string(i) + ", " + std::to_string(k) +
                         "] = " + std::to_string(x) + ": must be finite");
      v[i][k] = x;
    }
  return v;
}

/// SIGINT/SIGTERM handlers of the interpreter, put back when a run returns (the runner installs
/// its own, which write a checkpoint and stop).
struct SignalGuard {
  struct sigaction int_ {
  }, term_{};
  SignalGuard() {
    sigaction(SIGINT, nullptr, &int_);
    sigaction(SIGTERM, nullptr, &term_);
  }
  ~SignalGuard() {
    sigaction(SIGINT, &int_, nullptr);
    sigaction(SIGTERM, &term_, nullptr);
  }
};

/// Jobs of this process running now: at most one, because the stop flag that SIGINT and the
/// callbacks set is the process's (protocol/runner.cpp), and so are the signal handlers.
std::atomic<int> g_running{0};

/// A Job and the Python side of its progress callback.
struct PyJob {
  std::unique_ptr<Job> job;
  py::object callback = py::none();
  bool callback_stopped = false;
  bool running = false;                        ///< inside run() (the GIL released, or in the callback)
  bool in_callback = false;                    ///< the progress callback is being called, on the run's thread
  std::optional<py::error_already_set> error;  ///< raised inside the callback

  void hook() {
    job->set_progress([this](const ProgressInfo& p) {
      py::gil_scoped_acquire gil;
      if (callback.is_none()) return true;
      struct InCallback {
        bool& b;
        explicit InCallback(bool& x) : b(x) { b = true; }
        ~InCallback() { b = false; }
      } in{in_callback};
      try {
        const py::dict d("stage"_a = p.stage, "stage_index"_a = p.stage_index, "stages"_a = p.stages,
                         "step"_a = p.step, "time"_a = p.time, "stage_time"_a = p.stage_time,
                         "t_max"_a = p.t_max, "ke_per_rod"_a = p.ke_per_rod, "max_speed"_a = p.max_speed,
                         "contacts"_a = p.contacts, "sliding_fraction"_a = p.sliding_fraction,
                         "stage_done"_a = p.stage_done);
        const py::object r = callback(d);
        if (!r.is_none() && !r.cast<bool>()) {
          callback_stopped = true;
          return false;
        }
        return true;
      } catch (py::error_already_set& e) {
        error.emplace(std::move(e));
        return false;
      }
    });
  }

  Job& get() {
    if (!job) throw InputError("this Job is closed");
    return *job;
  }
  /// The Job, for calls that change it: refused while it runs (from its callback or a thread).
  Job& idle(const char* what) {
    Job& j = get();
    if (running)
      throw InputError(std::string(what) +
                       ": the Job is running (a call from its progress callback or from another thread); "
                       "wait for run() to return");
    return j;
  }
  /// The Job, for calls that read its engine: from its own callback, or while it does not run.
  Job& readable(const char* what) {
    Job& j = get();
    if (running && !in_callback)
      throw InputError(std::string(what) +
                       ": the Job is running in another thread; call it from the progress callback or after "
                       "run() returns");
    return j;
  }

  py::object run(std::optional<long long> steps, std::optional<std::string> stage, py::object progress) {
    Job& j = idle("run");
    if (steps && *steps < 0)
      throw InputError("steps = " + std::to_string(*steps) + ": must be >= 0 (or None)");
    if (g_running.fetch_add(1) > 0) {
      g_running.fetch_sub(1);
      throw InputError(
          "another Job of this process is running: run one at a time (SIGINT and the stop request are the "
          "process's)");
    }
    struct Restore {  // what this call changed, put back however it ends
      PyJob& p;
      py::object saved;
      ~Restore() {
        p.callback = std::move(saved);
        p.running = false;
        g_running.fetch_sub(1);
      }
    } restore{*this, callback};
    if (!progress.is_none()) callback = progress;
    callback_stopped = false;
    error.reset();
    running = true;
    std::string stopped;
    try {
      SignalGuard signals;
      py::gil_scoped_release nogil;
      try {
        j.run(steps ? *steps : -1, stage ? *stage : std::string());
      } catch (const Interrupted& e) {
        stopped = e.what();
        if (stopped.empty()) stopped = "interrupted";
      }
    } catch (...) {
      if (error) {  // the callback's own exception, which stopped the run, comes first
        py::error_already_set e = std::move(*error);
        error.reset();
        throw e;
      }
      throw;
    }
    if (error) {
      py::error_already_set e = std::move(*error);
      error.reset();
      throw e;
    }
    if (!stopped.empty() && !callback_stopped) {
      PyErr_SetString(PyExc_KeyboardInterrupt, stopped.c_str());
      throw py::error_already_set();
    }
    return from_json(j.summary());
  }

  /// The engine, for reading (edit = false) or changing it.
  std::shared_ptr<Simulation> sim(const char* what, bool edit) {
    auto s = (edit ? idle(what) : readable(what)).simulation();
    if (!s)
      throw InputError("the run has no state yet: its first stage has not run (job.run(stage=\"prepare\"))");
    return s;
  }
};

std::unique_ptr<PyJob> wrap(std::unique_ptr<Job> j, py::object progress) {
  auto p = std::make_unique<PyJob>();
  p->job = std::move(j);
  p->callback = std::move(progress);
  p->hook();
  return p;
}

RunOptions run_options(const std::string& out, std::optional<int> threads, bool overwrite, bool break_lock) {
  RunOptions o;
  o.out_dir = out;
  if (out.empty()) throw InputError("out = '': a run directory is needed");
  if (threads) {
    if (*threads < 0 || *threads > 4096)
      throw InputError("threads = " + std::to_string(*threads) + ": must be in [0, 4096] (0 = all cores)");
    o.threads = *threads;
  }
  o.progress = "off";
  o.overwrite = overwrite;
  o.break_lock = break_lock;
  return o;
}

}  // namespace
}  // namespace rodpile::python

using namespace rodpile;
using namespace rodpile::python;

PYBIND11_MODULE(_rodpile, m) {
  m.doc() = "rodpile's compiled core; use the rodpile package, which wraps it";
  m.attr("version") = kVersion;
  m.attr("git") = kGitHash;

  static py::exception<ConfigError> config_error(m, "ConfigError", PyExc_ValueError);
  static py::exception<InputError> input_error(m, "InputError", PyExc_ValueError);
  static py::exception<io::LockedError> locked_error(m, "LockedError", PyExc_RuntimeError);
  static py::exception<io::WriteError> write_error(m, "WriteError", PyExc_OSError);
  static py::exception<BlowUpError> blowup_error(m, "BlowUpError", PyExc_RuntimeError);
  static py::exception<AlreadyFinished> finished_error(m, "AlreadyFinished", PyExc_RuntimeError);
  static py::exception<io::FormatError> format_error(m, "FormatError", PyExc_ValueError);
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const ConfigError& e) {
      config_error(e.what());
    } catch (const InputError& e) {
      input_error(e.what());
    } catch (const io::LockedError& e) {
      locked_error(e.what());
    } catch (const io::WriteError& e) {
      write_error(e.what());
    } catch (const BlowUpError& e) {
      blowup_error(e.what());
    } catch (const AlreadyFinished& e) {
      finished_error(e.what());
    } catch (const io::FormatError& e) {
      format_error(e.what());
    }
  });

  // ---- configuration ---------------------------------------------------------------------
  py::class_<RunConfig>(m, "Config",
                        "A validated, resolved run configuration (docs/config.md lists every key)")
      .def_static(
          "from_file",
          [](const std::string& path, const std::vector<std::string>& set) {
            return parse_config_file(path, set);
          },
          "path"_a, "set"_a = std::vector<std::string>{},
          "Read a TOML file; `set` holds overrides as `rodpile run --set` takes them (\"contact.mu = 0.05\")")
      .def_static(
          "from_toml",
          [](const std::string& text, const std::string& source, const std::vector<std::string>& set) {
            return parse_config_string(text, source, set);
          },
          "text"_a, "source"_a = "<string>", "set"_a = std::vector<std::string>{},
          "Parse TOML text (every key not given takes its documented default)")
      .def_static("default_job", &default_job, "The built-in default job of `rodpile run` without a config")
      .def(
          "to_toml", [](const RunConfig& c) { return to_toml(c); }, "The resolved config as TOML (every key)")
      .def(
          "to_dict", [](const RunConfig& c) { return from_json(to_json(c)); },
          "The resolved config as a dict")
      .def(
          "warnings", [](const RunConfig& c) { return config_warnings(c); }, "Non-fatal advice")
      .def("__eq__", [](const RunConfig& a, const RunConfig& b) { return to_toml(a) == to_toml(b); });

  // ---- states ----------------------------------------------------------------------------
  py::class_<PyState>(
      m, "State",
      "The rods at one moment. Per-rod arrays are read-only numpy views in slot order (row i is "
      "the rod ids[i]); units: d, tau, m.")
      .def_property_readonly("n", [](const PyState& p) { return p.s->size(); })
      .def("__len__", [](const PyState& p) { return p.s->size(); })
      .def_property_readonly(
          "time", [](const PyState& p) { return p.s->time; }, "simulated time [tau]")
      .def_property_readonly("step", [](const PyState& p) { return p.s->step; })
      .def_property_readonly("ids",
                             [](const PyState& p) { return view(p.s, p.s->id.data(), p.s->size(), 1); })
      .def_property_readonly(
          "positions", [](const PyState& p) { return view(p.s, &p.s->pos.data()->x, p.s->size(), 3); },
          "centres of mass, (N, 3) [d], wrapped into the box on periodic axes")
      .def_property_readonly(
          "quaternions", [](const PyState& p) { return view(p.s, &p.s->quat.data()->w, p.s->size(), 4); },
          "orientations (w, x, y, z), (N, 4); the axis is R(q) e_z")
      .def_property_readonly(
          "velocities", [](const PyState& p) { return view(p.s, &p.s->vel.data()->x, p.s->size(), 3); },
          "(N, 3) [d/tau]")
      .def_property_readonly(
          "angular_momenta",
          [](const PyState& p) { return view(p.s, &p.s->angmom.data()->x, p.s->size(), 3); },
          "lab frame, (N, 3) [m d^2/tau]")
      .def_property_readonly(
          "images", [](const PyState& p) { return view(p.s, p.s->image.data()->data(), p.s->size(), 3); },
          "periodic image counters, (N, 3) int: unwrapped = positions + images * box lengths")
      .def_property_readonly(
          "axes",
          [](const PyState& p) {
            std::vector<Vec3> v(p.s->size());
            for (std::size_t i = 0; i < v.size(); ++i) v[i] = p.s->axis(i);
            return vec3_copy(v);
          },
          "unit backbone axes, (N, 3) (a copy)")
      .def_property_readonly(
          "angular_velocities",
          [](const PyState& p) {
            std::vector<Vec3> v(p.s->size());
            for (std::size_t i = 0; i < v.size(); ++i) v[i] = p.s->omega(i);
            return vec3_copy(v);
          },
          "lab frame, (N, 3) [1/tau] (a copy)")
      .def_property_readonly(
          "box", [](const PyState& p) { return box_dict(p.s->box); },
          "lo, hi [d] and which axes are periodic")
      .def_property_readonly(
          "shape",
          [](const PyState& p) {
            const RodShape& s = p.s->shape;
            return py::dict("diameter"_a = s.diameter, "length"_a = s.length, "mass"_a = s.mass,
                            "inertia_perp"_a = s.inertia_perp, "inertia_axial"_a = s.inertia_axial,
                            "volume"_a = s.volume());
          },
          "d, l [d], m, I [m d^2], v_p [d^3]")
      .def_property_readonly(
          "live", [](const PyState& p) { return p.live; }, "a view of a Job's engine (see Job.state)")
      .def(
          "kinetic_energy",
          [](const PyState& p) {
            return py::make_tuple(p.s->kinetic_translational(), p.s->kinetic_rotational());
          },
          "(translational, rotational) [k_n d^2]");

  py::class_<PyContacts>(
      m, "Contacts",
      "The contacts of one moment; arrays() gives numpy copies: ids, point, normal, forces "
      "[k_n d], overlap [d], flags, side/end kind")
      .def("__len__", [](const PyContacts& c) { return c.c->size(); })
      .def_property_readonly("step", [](const PyContacts& c) { return c.step; })
      .def_property_readonly("time", [](const PyContacts& c) { return c.time; })
      .def_property_readonly("box", [](const PyContacts& c) { return box_dict(c.box); })
      .def("arrays", &contacts_dict);

  // ---- files -----------------------------------------------------------------------------
  m.def(
      "read_dump",
      [](const std::string& path, std::size_t frame) {
        return PyState{std::make_shared<const State>(io::read_dump(path, frame)), false};
      },
      "path"_a, "frame"_a = 0, "A frame of a LAMMPS-style dump written by rodpile (.gz too)");
  m.def(
      "read_contacts",
      [](const std::string& path, std::size_t frame) {
        io::ContactFrame f = io::read_contacts_dump(path, frame);
        return PyContacts{std::make_shared<const ContactList>(std::move(f.contacts)), f.step, f.time, f.box};
      },
      "path"_a, "frame"_a = 0, "A frame of a contact dump");
  m.def(
      "read_checkpoint",
      [](const std::string& path) {
        CheckpointData c = io::read_checkpoint(path);
        py::dict d("stage_index"_a = c.stage_index, "stage_step"_a = c.stage_step,
                   "config_toml"_a = c.config_toml, "scalars"_a = c.scalars,
                   "pair_histories"_a = c.pair_history.size(), "floor_histories"_a = c.floor_history.size(),
                   "forces"_a = vec3_copy(c.force), "torques"_a = vec3_copy(c.torque));
        d["state"] = PyState{std::make_shared<const State>(std::move(c.state)), false};
        return d;
      },
      "path"_a, "A checkpoint: its state, stage, bookkeeping, resolved config and saved forces");
  m.def(
      "run_status",
      [](const std::string& dir) { return std::string(rundir::status_name(rundir::status(dir))); }, "dir"_a,
      "What a run directory holds: missing, empty, running, failed, resumable, stopped or done");
  m.def(
      "read_summary", [](const std::string& dir) { return from_json(rundir::read_summary(dir)); }, "dir"_a);
  m.def(
      "find_stage",
      [](py::object summary, const std::string& name) -> py::object {
        const json s = to_json_value(summary);
        const json* st = rundir::find_stage(s, name);
        return st ? from_json(*st) : py::none();
      },
      "summary"_a, "name"_a, "The last finished stage of that name in a summary (the rule of every reader)");
  m.def(
      "read_csv",
      [](const std::string& path) {
        rundir::CsvTable t = rundir::read_csv(path);
        return py::make_tuple(t.columns, t.rows);
      },
      "path"_a, "A CSV log (thermo.csv, collapse_nout.csv): (columns, rows of strings)");
  m.def(
      "list_frames",
      [](const std::string& dir) {
        py::list l;
        for (const auto& f : rundir::list_frames(dir))
          l.append(
              py::make_tuple(f.step, f.dump.string(),
                             f.contacts.empty() ? py::object(py::none()) : py::str(f.contacts.string())));
        return l;
      },
      "dir"_a,
      "traj/ frames of a run directory: (step, dump path, contact dump path or None), in step order");
  m.attr("THERMO_COLUMNS") = std::string(rundir::kThermoHeader);

  // ---- observables -----------------------------------------------------------------------
  m.def(
      "analyze_frame",
      [](const PyState& st, std::optional<PyContacts> contacts, std::optional<PyState> reference,
         py::dict params) {
        analysis::AnalysisParams p;
        for (auto item : params) {
          const std::string k = py::str(item.first);
          const py::handle v = item.second;
          if (k == "y_lo")
            p.y_lo = v.cast<double>();
          else if (k == "y_hi")
            p.y_hi = v.cast<double>();
          else if (k == "z0")
            p.z0 = v.cast<double>();
          else if (k == "mu")
            p.mu = v.cast<double>();
          else if (k == "kt")
            p.kt = v.cast<double>();
          else if (k == "slip_threshold")
            p.slip_threshold = v.cast<double>();
          else if (k == "slip_window")
            p.slip_window = v.cast<double>();
          else if (k == "g")
            p.g = v.cast<double>();
          else if (k == "phi0")
            p.phi0 = v.cast<double>();
          else if (k == "n_bins")
            p.n_bins = v.cast<int>();
          else if (k == "orientation_bins")
            p.orientation_bins = v.cast<int>();
          else if (k == "z_bin")
            p.z_bin = v.cast<double>();
          else if (k == "strain_cutoff")
            p.strain.cutoff = v.cast<double>();
          else
            throw InputError("analyze_frame: unknown parameter '" + k +
                             "' (y_lo, y_hi, z0, mu, kt, slip_threshold, slip_window, g, phi0, n_bins, "
                             "orientation_bins, z_bin, strain_cutoff)");
        }
        if (p.n_bins < 1 || p.n_bins > 100000)
          throw InputError("n_bins = " + std::to_string(p.n_bins) + ": must be in [1, 100000]");
        if (p.orientation_bins < 1 || p.orientation_bins > 100000)
          throw InputError("orientation_bins = " + std::to_string(p.orientation_bins) +
                           ": must be in [1, 100000]");
        const ContactList none;
        const ContactList& cl = contacts ? *contacts->c : none;
        analysis::FrameAnalysis fa;
        {
          py::gil_scoped_release nogil;
          fa = analysis::analyze_frame(*st.s, cl, p, reference ? reference->s.get() : nullptr);
        }
        py::dict scalars;
        for (const auto& [k, v] : fa.scalars) scalars[py::str(k)] = v.mean();
        py::dict d("time"_a = fa.time, "step"_a = fa.step, "scalars"_a = scalars,
                   "orientation"_a = orientation_dict(fa.orientation),
                   "contacts"_a = profile_dict(fa.contacts), "forces"_a = profile_dict(fa.forces),
                   "pressure"_a = profile_dict(fa.pressure), "sliding_z"_a = profile_dict(fa.sliding_z),
                   "mobilisation"_a = profile_dict(fa.mobilisation));
        if (fa.strain) {
          const analysis::StrainResult& s = *fa.strain;
          std::vector<std::int64_t> ids(reference->s->id);
          d["strain"] = py::dict("ids"_a = py::array_t<std::int64_t>(py::cast(ids)),
                                 "shear"_a = py::array_t<double>(py::cast(s.shear)),
                                 "d2min"_a = py::array_t<double>(py::cast(s.d2min)),
                                 "neighbors"_a = py::array_t<int>(py::cast(s.neighbors)),
                                 "valid"_a = py::array_t<std::uint8_t>(py::cast(s.valid)),
                                 "cutoff"_a = s.cutoff, "n_valid"_a = s.n_valid);
        }
        return d;
      },
      "state"_a, "contacts"_a = py::none(), "reference"_a = py::none(), "params"_a = py::dict(),
      "Every observable of the paper for one frame (docs/analysis.md names each)");
  m.def(
      "orientation",
      [](const PyState& st, int bins, double z_lo, double z_hi) {
        if (bins < 1 || bins > 100000)
          throw InputError("bins = " + std::to_string(bins) + ": must be in [1, 100000]");
        return orientation_dict(analysis::orientation_stats(*st.s, bins, z_lo, z_hi));
      },
      "state"_a, "bins"_a = 20, "z_lo"_a = -1e300, "z_hi"_a = 1e300,
      "P(|cos theta|) and the order parameter 1 - 3 <cos^2 theta> (theta to z), rods with z in [z_lo, z_hi)");
  m.def(
      "outside",
      [](const PyState& st, double y_lo, double y_hi) {
        const analysis::OutsideCount c = analysis::count_outside(*st.s, y_lo, y_hi);
        return py::dict("n"_a = c.n, "n_out"_a = c.n_out, "f"_a = c.f, "time"_a = c.time);
      },
      "state"_a, "y_lo"_a, "y_hi"_a, "N_out (centres outside [y_lo, y_hi]) and f = N_out / N");

  m.def(
      "analyze_run",
      [](const std::string& dir, const std::string& out, bool plots, bool render, bool movie,
         double slip_threshold, double strain_cutoff, const std::string& progress) {
        analysis::AnalyzeOptions o;
        o.out = out;
        o.plots = plots;
        o.render = render;
        o.movie = movie;
        o.slip_threshold = slip_threshold;
        o.strain_cutoff = strain_cutoff;
        o.progress = progress;
        py::gil_scoped_release nogil;
        return analysis::analyze_run(dir, o);
      },
      "dir"_a, "out"_a = "", "plots"_a = true, "render"_a = true, "movie"_a = false,
      "slip_threshold"_a = 1e-3, "strain_cutoff"_a = 0.0, "progress"_a = "off",
      "`rodpile analyze RUN_DIR`: every frame's observables, plots, snapshots (and a movie) under out "
      "(default RUN_DIR/analysis); returns its exit status");

  // ---- runs ------------------------------------------------------------------------------
  py::class_<PyJob>(m, "Job", "A run driven from Python (see rodpile.Job)")
      .def_static(
          "fresh",
          [](const RunConfig& cfg, const std::string& out, std::optional<int> threads, bool overwrite,
             bool break_lock, py::object progress) {
            return wrap(Job::fresh(cfg, run_options(out, threads, overwrite, break_lock)), progress);
          },
          "config"_a, "out"_a, "threads"_a = py::none(), "overwrite"_a = false, "break_lock"_a = false,
          "progress"_a = py::none())
      .def_static(
          "resume",
          [](const std::string& dir, std::optional<int> threads, bool break_lock, py::object progress) {
            return wrap(Job::resume(dir, run_options(dir, threads, false, break_lock)), progress);
          },
          "dir"_a, "threads"_a = py::none(), "break_lock"_a = false, "progress"_a = py::none())
      .def_static(
          "branch",
          [](const std::string& from, const std::string& out, const std::vector<std::string>& set,
             bool zero_velocities, std::optional<int> threads, bool overwrite, py::object progress) {
            return wrap(Job::branch(from, set, run_options(out, threads, overwrite, false), zero_velocities),
                        progress);
          },
          "from_"_a, "out"_a, "set"_a = std::vector<std::string>{}, "zero_velocities"_a = false,
          "threads"_a = py::none(), "overwrite"_a = false, "progress"_a = py::none())
      .def("run", &PyJob::run, "steps"_a = py::none(), "stage"_a = py::none(), "progress"_a = py::none())
      .def_property_readonly("finished", [](PyJob& j) { return j.get().finished(); })
      .def_property_readonly("stage", [](PyJob& j) { return j.get().stage(); })
      .def_property_readonly("stage_index", [](PyJob& j) { return j.get().stage_index(); })
      .def_property_readonly("stage_step", [](PyJob& j) { return j.get().stage_step(); })
      .def_property_readonly("summary", [](PyJob& j) { return from_json(j.get().summary()); })
      .def_property_readonly("out_dir", [](PyJob& j) { return j.get().out_dir(); })
      .def_property_readonly("config", [](PyJob& j) { return j.get().config(); })
      .def_property(
          "progress", [](PyJob& j) { return j.callback; }, [](PyJob& j, py::object cb) { j.callback = cb; })
      .def(
          "state",
          [](PyJob& j) {
            const std::shared_ptr<Simulation> sim = j.sim("state", false);
            const State& st = sim->state();  // brings the slot-order copy up to date
            return PyState{std::shared_ptr<const State>(sim, &st), true};
          },
          "The engine's state now, as views of its memory (see the class docs for when they go stale)")
      .def(
          "contacts",
          [](PyJob& j) {
            const std::shared_ptr<Simulation> sim = j.sim("contacts", false);
            const State& st = sim->state();
            return PyContacts{std::make_shared<const ContactList>(sim->contacts()), st.step, st.time, st.box};
          },
          "The contacts now (a copy)")
      .def(
          "set_state",
          [](PyJob& j, py::object positions, py::object velocities, py::object angular_momenta) {
            const std::shared_ptr<Simulation> sim = j.sim("set_state", true);
            const std::size_t n = sim->state().size();
            std::optional<std::vector<Vec3>> x, v, L;
            if (!positions.is_none()) {
              // Rods may lie anywhere on open axes (a collapse spreads them beyond the walls'
              // box); the bound keeps the image counters and the cell grid in range.
              constexpr double kFar = 1e9;
              x = vec3_in(positions, n, "positions");
              for (std::size_t i = 0; i < n; ++i)
                for (int k = 0; k < 3; ++k)
                  if (std::fabs((*x)[i][k]) > kFar)
                    throw InputError("positions[" + std::to_string(i) + ", " + std::to_string(k) +
                                     "] = " + std::to_string((*x)[i][k]) + ": beyond |x| <= 1e9 d");
            }
            if (!velocities.is_none()) v = vec3_in(velocities, n, "velocities");
            if (!angular_momenta.is_none()) L = vec3_in(angular_momenta, n, "angular_momenta");
            State& ms = sim->mutable_state();
            const Box b = ms.box;
            for (std::size_t i = 0; i < n; ++i) {
              if (x) {
                Vec3 p = (*x)[i];
                for (int k = 0; k < 3; ++k)  // wrapped into the box on periodic axes, images counted
                  if (b.periodic[k]) {
                    const double len = b.length(k);
                    const double s = std::floor((p[k] - b.lo[k]) / len);
                    p[k] -= s * len;
                    ms.image[i][k] += static_cast<int>(s);
                  }
                ms.pos[i] = p;
              }
              if (v) ms.vel[i] = (*v)[i];
              if (L) ms.angmom[i] = (*L)[i];
            }
            sim->invalidate();  // forces and neighbour lists again before the next step
          },
          "positions"_a = py::none(), "velocities"_a = py::none(), "angular_momenta"_a = py::none(),
          "Edit the state, in slot order (as state() gives it); checked before anything changes")
      .def(
          "close",
          [](PyJob& j) {
            if (j.job) j.idle("close");
            j.job.reset();
          },
          "Release the run directory's lock (the Job cannot run after)");
}
