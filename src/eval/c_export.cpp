#include "nlinkrl/eval/c_export.hpp"

#include <algorithm>
#include <cmath>

#include <fmt/format.h>

#include "nlinkrl/util/error.hpp"

namespace nlinkrl {

namespace {

// The shortest text that reads back as the same value, as a C literal ("0.5f", "3.0", "-1e-05f").
template <class T>
std::string c_literal(T v, const char* what) {
  if (!std::isfinite(v)) throw UserError(fmt::format("export: {} is not finite ({})", what, v));
  std::string s = fmt::format("{}", v);
  if (s.find_first_of(".e") == std::string::npos) s += ".0";
  if constexpr (sizeof(T) == sizeof(float)) s += "f";
  return s;
}

// `static const TYPE NAME[N] = {...};`, eight values a line.
template <class T>
void emit_array(std::string& out, const char* type, const std::string& name, const T* v, size_t n,
                const std::string& what) {
  out += fmt::format("static const {} {}[{}] = {{", type, name, n);
  for (size_t i = 0; i < n; ++i) {
    out += i % 8 == 0 ? "\n    " : " ";
    out += c_literal(v[i], what.c_str());
    if (i + 1 < n) out += ",";
  }
  out += "\n};\n";
}

// No fused multiply-add in the header's functions, whatever the including file's flags: GCC
// takes it as a function attribute (it ignores the standard pragma, with a warning), clang as
// the C99 pragma at the start of each body.
constexpr const char* kExactMacro =
    "/* The sums as written, without fused multiply-adds, whatever the compiler's flags (GCC: an\n"
    " * attribute per function; clang: the C99 pragma in each body). */\n"
    "#if defined(__GNUC__) && !defined(__clang__)\n"
    "#define NLINKRL_POLICY_EXACT __attribute__((optimize(\"fp-contract=off\")))\n"
    "#else\n"
    "#define NLINKRL_POLICY_EXACT\n"
    "#endif\n";
constexpr const char* kExactPragma = "#if defined(__clang__)\n#pragma STDC FP_CONTRACT OFF\n#endif\n";

// The fixed-order pieces, written once per precision. T is "float" or "double"; the weights
// are float in both (the policy file's own values; a float widens to double exactly).
std::string affine_function(const char* name, const char* t) {
  // p0..p7 as eight scalars (an array indexed in a loop stays in memory at -O2).
  std::string body, tail;
  for (int l = 0; l < 8; ++l) {
    body += fmt::format("      p{0} += ({1})w[k + {0}] * x[k + {0}];\n", l, t);
    if (l < 7) tail += fmt::format("    if (k + {0} < cols) p{0} += ({1})w[k + {0}] * x[k + {0}];\n", l, t);
  }
  return fmt::format(
      "NLINKRL_POLICY_EXACT static inline void {0}(const float *W, const float *b, int rows, int cols,\n"
      "                                           const {1} *x, {1} *y) {{\n"
      "{4}"
      "  int i, k;\n"
      "  for (i = 0; i < rows; ++i) {{\n"
      "    const float *w = W + i * cols;\n"
      "    {1} p0 = 0, p1 = 0, p2 = 0, p3 = 0, p4 = 0, p5 = 0, p6 = 0, p7 = 0;\n"
      "    for (k = 0; k + 8 <= cols; k += 8) {{\n{2}    }}\n"
      "{3}"
      "    y[i] = ({1})b[i] + (((p0 + p1) + (p2 + p3)) + ((p4 + p5) + (p6 + p7)));\n"
      "  }}\n"
      "}}\n",
      name, t, body, tail, kExactPragma);
}

// fixed::tanh (util/fixed_math.hpp): the same literals, the same operations in the same order.
constexpr const char* kTanhF =
    "NLINKRL_POLICY_EXACT static inline float nlinkrl_policy_tanh_f(float x) {\n"
    "#if defined(__clang__)\n#pragma STDC FP_CONTRACT OFF\n#endif\n"
    "  const float c = 7.90531110763549805f;\n"
    "  const float a1 = 4.89352455891786e-03f, a3 = 6.37261928875436e-04f, a5 = 1.48572235717979e-05f,\n"
    "              a7 = 5.12229709037114e-08f, a9 = -8.60467152213735e-11f, a11 = 2.00018790482477e-13f,\n"
    "              a13 = -2.76076847742355e-16f;\n"
    "  const float b0 = 4.89352518554385e-03f, b2 = 2.26843463243900e-03f, b4 = 1.18534705686654e-04f,\n"
    "              b6 = 1.19825839466702e-06f;\n"
    "  const float lo = x < -c ? -c : x;\n"
    "  const float xc = c < lo ? c : lo;\n"
    "  const float x2 = xc * xc;\n"
    "  float p = x2 * a13 + a11, q;\n"
    "  p = x2 * p + a9;\n"
    "  p = x2 * p + a7;\n"
    "  p = x2 * p + a5;\n"
    "  p = x2 * p + a3;\n"
    "  p = x2 * p + a1;\n"
    "  p = xc * p;\n"
    "  q = x2 * b6 + b4;\n"
    "  q = x2 * q + b2;\n"
    "  q = x2 * q + b0;\n"
    "  return fabsf(x) < 0.0004f ? x : p / q;\n"
    "}\n";

std::string join(const std::vector<std::string>& v) {
  std::string s;
  for (size_t i = 0; i < v.size(); ++i) s += (i ? ", " : "") + v[i];
  return s;
}

}  // namespace

std::string c_header(const MlpController& policy, const CHeaderInfo& info) {
  const auto& layers = policy.layers();
  const int dim = policy.inputs();
  const MlpHead& head = policy.head();
  const auto& norm = policy.input_norm();
  const bool relu = policy.activation() == Activation::kRelu;
  const bool argmax = head.kind == MlpHead::Kind::kArgmax;
  int width = 1;  // the widest layer output: the two scratch buffers
  std::string shape = std::to_string(dim);
  for (const auto& l : layers) {
    width = std::max(width, static_cast<int>(l.weight.rows()));
    shape += "-" + std::to_string(l.weight.rows());
  }
  if (layers.size() > 1) shape += relu ? " ReLU" : " tanh";
  const size_t last = layers.size() - 1;

  std::string h;
  h += fmt::format(
      "/* {0}: an nlinkrl policy as plain C99, written by `nlinkrl export {0} --format c`.\n"
      " * Controller: {1}, {2} actions, network {3}{4}; system: {5}.\n"
      " *\n"
      " *   void nlinkrl_policy(const double state[{6}], double *force);  all arithmetic in double\n"
      " *   void nlinkrl_policy_f(const float state[{6}], float *force);  in float\n"
      " *\n"
      " * state = [{7}] (m, rad, m/s, rad/s; each\n"
      " * angle relative to the link below, 0 upright); *force is the cart force in newtons, within\n"
      " * +-{8}. No heap, no mutable static data (reentrant), only <math.h> (link with -lm).\n"
      " * The float variant repeats nlinkrl's own float evaluation (its summation order, its tanh,\n"
      " * the normaliser in double): it gives the forces nlinkrl evaluated, bit for bit, with IEEE\n"
      " * float arithmetic (not with -ffast-math; fused multiply-adds are switched off here, below).\n"
      " * The double variant\n"
      " * computes the same network (the same float weights) in double, tanh from exp().\n"
      " */\n"
      "#ifndef NLINKRL_POLICY_H\n#define NLINKRL_POLICY_H\n\n#include <math.h>\n\n"
      "#define NLINKRL_POLICY_STATE_DIM {6}\n#define NLINKRL_POLICY_FORCE_MAX {9}\n\n",
      info.source, info.kind, info.action, shape, norm ? ", normalised inputs" : "", info.system, dim,
      join(info.state_names), fmt::format("{:g}", info.force_max), c_literal(info.force_max, "force_max"));

  for (size_t i = 0; i < layers.size(); ++i) {
    const auto& l = layers[i];
    h += fmt::format("/* layer {}: {} x {} weights (row-major, outputs x inputs) and {} biases */\n", i,
                     l.weight.rows(), l.weight.cols(), l.bias.size());
    std::vector<float> w;
    for (Eigen::Index r = 0; r < l.weight.rows(); ++r)
      for (Eigen::Index c = 0; c < l.weight.cols(); ++c) w.push_back(l.weight(r, c));
    emit_array(h, "float", fmt::format("nlinkrl_policy_w{}", i), w.data(), w.size(), "a weight");
    emit_array(h, "float", fmt::format("nlinkrl_policy_b{}", i), l.bias.data(), static_cast<size_t>(l.bias.size()),
               "a bias");
  }
  if (norm) {
    h += "/* observation normaliser: x = clamp((state - mean) / std, -clip, clip), in double */\n";
    emit_array(h, "double", "nlinkrl_policy_obs_mean", norm->mean.data(), norm->mean.size(), "a normaliser mean");
    emit_array(h, "double", "nlinkrl_policy_obs_std", norm->std_dev.data(), norm->std_dev.size(),
               "a normaliser deviation");
    h += fmt::format("static const double nlinkrl_policy_obs_clip = {};\n", c_literal(norm->clip, "the clip"));
  }
  h += std::string("\n") + kExactMacro;
  h += "\n/* y[i] = b[i] + sum over k of W[i][k] x[k], summed as eight partial sums p_l (k = l mod 8,\n"
       " * ascending k), then ((p0 + p1) + (p2 + p3)) + ((p4 + p5) + (p6 + p7)). */\n";
  h += affine_function("nlinkrl_policy_affine_f", "float");
  h += affine_function("nlinkrl_policy_affine", "double");
  if (layers.size() > 1 && !relu) {
    h += "\n" + std::string(kTanhF);
    // exp() is table-driven in glibc: 2.5x quicker than its tanh(), within 3.4e-16 of it.
    h += "\n/* tanh in double as 1 - 2 / (exp(2x) + 1): within 4e-16 of tanh(x), and quicker */\n"
         "NLINKRL_POLICY_EXACT static inline double nlinkrl_policy_tanh(double x) { return 1.0 - 2.0 / (exp(2.0 * x) + 1.0); }\n";
  }

  // One entry point per precision.
  for (const bool is_float : {false, true}) {
    const char* t = is_float ? "float" : "double";
    const std::string suffix = is_float ? "_f" : "";
    h += fmt::format("\nNLINKRL_POLICY_EXACT static inline void nlinkrl_policy{0}(const {1} state[{2}], {1} *force) {{\n{3}",
                     suffix, t, dim, kExactPragma);
    h += fmt::format("  {0} x[{1}], h0[{2}], h1[{2}], a;\n  int i;\n", t, dim, width);
    if (layers.size() == 1) h += "  (void)h1;\n";  /* one layer: h1 unused */
    if (norm) {
      h += fmt::format("  for (i = 0; i < {}; ++i) {{\n", dim);
      h += "    const double v = ((double)state[i] - nlinkrl_policy_obs_mean[i]) / nlinkrl_policy_obs_std[i];\n";
      h += fmt::format("    x[i] = ({})(v < -nlinkrl_policy_obs_clip ? -nlinkrl_policy_obs_clip\n"
                       "              : nlinkrl_policy_obs_clip < v ? nlinkrl_policy_obs_clip : v);\n  }}\n",
                       t);
    } else {
      h += fmt::format("  for (i = 0; i < {}; ++i) x[i] = state[i];\n", dim);
    }
    for (size_t i = 0; i <= last; ++i) {
      const auto rows = layers[i].weight.rows(), cols = layers[i].weight.cols();
      const std::string in = i == 0 ? "x" : fmt::format("h{}", (i - 1) % 2), out = fmt::format("h{}", i % 2);
      h += fmt::format("  nlinkrl_policy_affine{0}(nlinkrl_policy_w{1}, nlinkrl_policy_b{1}, {2}, {3}, {4}, {5});\n",
                       suffix, i, rows, cols, in, out);
      if (i < last) {
        const std::string act = relu ? fmt::format("{0}[i] < 0 ? 0 : {0}[i]", out)
                                     : fmt::format("{}({}[i])", is_float ? "nlinkrl_policy_tanh_f" : "nlinkrl_policy_tanh", out);
        h += fmt::format("  for (i = 0; i < {}; ++i) {}[i] = {};\n", rows, out, act);
      }
    }
    const std::string y = fmt::format("h{}", last % 2);
    const std::string scale = is_float ? c_literal(head.scale, "the force scale")
                                       : c_literal(static_cast<double>(head.scale), "the force scale");
    if (argmax) {
      // torch.argmax: the first of equal logits, so a tie pushes left.
      h += fmt::format("  a = {0}[1] > {0}[0] ? {1} : -{1};\n", y, scale);
    } else {
      const std::string lim = is_float ? c_literal(head.limit, "the clamp")
                                       : c_literal(static_cast<double>(head.limit), "the clamp");
      h += fmt::format("  a = {0}[0] < -{1} ? -{1} : {1} < {0}[0] ? {1} : {0}[0];\n  a = a * {2};\n", y, lim, scale);
    }
    h += "  *force = a;\n}\n";
  }
  h += "\n#endif /* NLINKRL_POLICY_H */\n";
  return h;
}

}  // namespace nlinkrl
