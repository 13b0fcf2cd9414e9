"""The course framework's C++ API as a submission kind: the student's ``quat.h``, ``rigtform.h``…

A course submission is the framework's headers as the student has them (``cvec.h``,
``matrix4.h``, ``quat.h`` with ``Quat``, ``rigtform.h`` with ``RigTForm``, and whatever
header holds ``makeMixedFrame`` and ``doMtoOwrtA``), with no QuatLab-specific file. The grader
writes a driver (:func:`driver_source`) that includes every ``.h`` of the submission and, for
the suite it is asked for, calls the course's function on each case: ``slerp(q0, q1, alpha)``,
``A * B``, ``doMtoOwrtA(M, O, A)``… It is compiled once and run once per suite, like the
``extern "C"`` kind, in the same sandbox with the same limits.

**Partial submissions.** Whether a function exists is decided per function at compile time
(SFINAE on the call expression itself, so ``const``/non-``const`` parameters, by value or by
reference, and extra default arguments all compile): the driver of a submission without
``slerp`` still compiles, and that suite alone fails, naming the signature looked for. A
function declared but defined nowhere is linked with its symbol left unresolved and bound
lazily (``-rdynamic -z lazy``): calling it stops only its own suite's process, and the grader
says which symbol is missing.

**The protocol** (trusted on neither side): the grader writes each case as one line, its id then
its numbers (:func:`case_line`); the driver writes one JSON line per case to the answers file
descriptor, ``{"id", "output"}`` or ``{"id", "error"}``, or one ``{"load_error"}`` when the
suite's function is missing, exactly as ``autograde_runner.py`` does.
"""

from __future__ import annotations

import dataclasses
import re
import shutil
import subprocess

DRIVER = "ql_driver.cpp"
PROGRAM = "ql_driver"
#: The framework's headers in the order they build on each other; any other .h comes after.
FRAMEWORK_ORDER = ("cvec.h", "matrix4.h", "quat.h", "rigtform.h")
HEADER_NAME = re.compile(r"^[A-Za-z0-9_][A-Za-z0-9_.+-]*\.h$")  # nothing that could break out of #include "…"


@dataclasses.dataclass(frozen=True)
class Call:
    args: tuple  #: (input key, kind): "q" a Quat, "d" a double, "v4" a Cvec4, "rbt" a RigTForm, "axis" x/y/z
    result: str  #: "q", "v4", "m4" (a Matrix4 read as m(row, col)) or "rbt"
    expr: str  #: the C++ call, {0}, {1}… the arguments
    signature: str  #: what a student reads when it is missing


#: Every suite the course's API can answer. (conjugate, lerp, the axis-angle forms, interpolate,
#: keyframes, arcball and motion have no function of the framework: not graded for this kind.)
CALLS: dict[str, Call] = {
    "multiply": Call((("a", "q"), ("b", "q")), "q", "{0} * {1}", "Quat Quat::operator*(const Quat& p) const (q * p)"),
    "inverse": Call((("q", "q"),), "q", "inv({0})", "Quat inv(const Quat& q)"),
    "normalize": Call((("q", "q"),), "q", "normalize({0})", "Quat normalize(const Quat& q)"),
    "apply": Call((("q", "q"), ("v", "v4")), "v4", "{0} * {1}", "Cvec4 Quat::operator*(const Cvec4& a) const (q * a)"),
    "make_rotation": Call((("axis", "axis"), ("angle_deg", "d")), "q",
                          "({0} == 0 ? Q::makeXRotation({1}) : {0} == 1 ? Q::makeYRotation({1}) : Q::makeZRotation({1}))",
                          "static Quat Quat::makeXRotation(double ang), and makeYRotation, makeZRotation (degrees)"),
    "to_matrix": Call((("q", "q"),), "m4", "quatToMatrix({0})", "Matrix4 quatToMatrix(const Quat& q)"),
    "cn": Call((("q", "q"),), "q", "cn({0})", "Quat cn(const Quat& q)"),
    "pow": Call((("q", "q"), ("alpha", "d")), "q", "pow({0}, {1})", "Quat pow(const Quat& q, double alpha)"),
    "slerp": Call((("q0", "q"), ("q1", "q"), ("alpha", "d")), "q", "slerp({0}, {1}, {2})",
                  "Quat slerp(const Quat& q0, const Quat& q1, double alpha)"),
    "rbt_multiply": Call((("a", "rbt"), ("b", "rbt")), "rbt", "{0} * {1}",
                         "RigTForm RigTForm::operator*(const RigTForm& a) const (A * B)"),
    "rbt_inverse": Call((("a", "rbt"),), "rbt", "inv({0})", "RigTForm inv(const RigTForm& tform)"),
    "rbt_apply": Call((("a", "rbt"), ("v", "v4")), "v4", "{0} * {1}",
                      "Cvec4 RigTForm::operator*(const Cvec4& a) const (A * a)"),
    "rbt_to_matrix": Call((("a", "rbt"),), "m4", "rigTFormToMatrix({0})",
                          "Matrix4 rigTFormToMatrix(const RigTForm& tform)"),
    "mixed_frame": Call((("o", "rbt"), ("e", "rbt")), "rbt", "makeMixedFrame({0}, {1})",
                        "RigTForm makeMixedFrame(const RigTForm& objRbt, const RigTForm& eyeRbt)"),
    "do_m_to_o_wrt_a": Call((("m", "rbt"), ("o", "rbt"), ("a", "rbt")), "rbt", "doMtoOwrtA({0}, {1}, {2})",
                            "RigTForm doMtoOwrtA(const RigTForm& M, const RigTForm& O, const RigTForm& A)"),
}

#: What reading a case and writing an answer need of the framework (checked like a function).
QUAT_IO = "Quat(double w, double x, double y, double z) and q[i]"
RBT_IO = "RigTForm(const Cvec3& t, const Quat& r), getTranslation() and getRotation()"


def headers(names) -> list[str]:
    """The submission's headers the driver includes, in the framework's order, then by name."""
    hs = sorted(n for n in names if HEADER_NAME.match(n))
    return [h for h in FRAMEWORK_ORDER if h in hs] + [h for h in hs if h not in FRAMEWORK_ORDER]


def case_line(suite: str, case: dict) -> str:
    """One case for the driver: its id, then its numbers in the order of the call's arguments."""
    numbers = []
    for key, kind in CALLS[suite].args:
        value = case["input"][key]
        if kind == "rbt":
            numbers += [*value["t"], *value["r"]]
        elif kind == "axis":
            numbers.append("xyz".index(value))
        elif kind == "d":
            numbers.append(value)
        else:
            numbers += list(value)
    return " ".join([case["id"], *(repr(float(x)) for x in numbers)]) + "\n"


def _declval(kind: str) -> str:
    return {"q": "std::declval<Q&>()", "rbt": "std::declval<R&>()", "v4": "std::declval<Cvec4&>()",
            "d": "std::declval<double&>()", "axis": "std::declval<int&>()"}[kind]


_READ = {"q": "ql_quat<Q>()", "rbt": "ql_rbt<Q, R>()", "v4": "ql_cvec4()", "d": "ql_num()", "axis": "(int)ql_num()"}

_PRELUDE = r'''// Generated by QuatLab's grader (server/course_api.py): calls the course API of the headers above.
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <type_traits>
#include <utility>

static FILE* ql_out = nullptr;

static double ql_num() {
  double x = 0;
  if (std::scanf("%lf", &x) != 1) std::exit(3);
  return x;
}
template <class Q> Q ql_quat() { double w = ql_num(), x = ql_num(), y = ql_num(), z = ql_num(); return Q(w, x, y, z); }
static Cvec4 ql_cvec4() { double x = ql_num(), y = ql_num(), z = ql_num(), w = ql_num(); return Cvec4(x, y, z, w); }
template <class Q, class R> R ql_rbt() {
  double x = ql_num(), y = ql_num(), z = ql_num();
  return R(Cvec3(x, y, z), ql_quat<Q>());
}

static void ql_text(const char* s) {  // a JSON string
  std::fputc('"', ql_out);
  for (; *s; ++s) {
    const unsigned char c = (unsigned char)*s;
    if (c == '"' || c == '\\') std::fprintf(ql_out, "\\%c", c);
    else if (c < 0x20 || c >= 0x7f) std::fprintf(ql_out, "\\u%04x", c < 0x20 ? c : 0xfffd);
    else std::fputc(c, ql_out);
  }
  std::fputc('"', ql_out);
}
static void ql_put(double x) {  // JSON numbers; NaN and infinities as Python's json writes them
  if (x != x) std::fputs("NaN", ql_out);
  else if (x > 1.7976931348623157e308) std::fputs("Infinity", ql_out);
  else if (x < -1.7976931348623157e308) std::fputs("-Infinity", ql_out);
  else std::fprintf(ql_out, "%.17g", x);
}
template <class V> void ql_list(V& v, int n) {
  std::fputc('[', ql_out);
  for (int i = 0; i < n; ++i) { if (i) std::fputs(", ", ql_out); ql_put(v[i]); }
  std::fputc(']', ql_out);
}
template <class T> void ql_put_q(T q) { ql_list(q, 4); }
template <class T> void ql_put_v4(T v) { ql_list(v, 4); }
template <class M> void ql_put_m4(M m) {
  std::fputc('[', ql_out);
  for (int i = 0; i < 4; ++i) {
    if (i) std::fputs(", ", ql_out);
    std::fputc('[', ql_out);
    for (int j = 0; j < 4; ++j) { if (j) std::fputs(", ", ql_out); ql_put(m(i, j)); }
    std::fputc(']', ql_out);
  }
  std::fputc(']', ql_out);
}
template <class A> void ql_put_rbt(A a) {
  auto t = a.getTranslation();
  auto r = a.getRotation();
  std::fputs("{\"t\": ", ql_out); ql_list(t, 3); std::fputs(", \"r\": ", ql_out); ql_list(r, 4); std::fputc('}', ql_out);
}

static void ql_missing(const char* signature) {
  char text[600];
  std::snprintf(text, sizeof text, "your headers have no %s (looked for in every .h of your submission; "
                "a function of your own .cpp files is not seen)", signature);
  std::fputs("{\"load_error\": ", ql_out); ql_text(text); std::fputs("}\n", ql_out); std::fflush(ql_out);
}
static void ql_error(const char* id, const char* what) {
  std::fprintf(ql_out, "{\"id\": \"%s\", \"error\": ", id); ql_text(what); std::fputs("}\n", ql_out); std::fflush(ql_out);
}

// Whether the framework's types can be built from a case and read back (they are needed by every suite).
template <class Q, class = void> struct ql_quat_io : std::false_type {};
template <class Q> struct ql_quat_io<Q, std::void_t<decltype(Q(1.0, 0.0, 0.0, 0.0)),
    decltype((double)std::declval<Q&>()[0])>> : std::true_type {};
template <class Q, class R, class = void> struct ql_rbt_io : std::false_type {};
template <class Q, class R> struct ql_rbt_io<Q, R, std::void_t<decltype(R(std::declval<Cvec3&>(), std::declval<Q&>())),
    decltype(std::declval<R&>().getTranslation()), decltype(std::declval<R&>().getRotation())>> : std::true_type {};

// Each case: its id, then its numbers; the answer is computed before its line is begun.
template <class F> void ql_each(F answer) {
  char id[64];
  while (std::scanf("%63s", id) == 1) {
    bool begun = false;
    try {
      answer(id, begun);
    } catch (const std::exception& e) {
      if (begun) std::fputs("\n", ql_out);
      char what[600];
      std::snprintf(what, sizeof what, "threw %s", e.what());
      ql_error(id, what);
    } catch (...) {
      if (begun) std::fputs("\n", ql_out);
      ql_error(id, "threw an exception");
    }
    std::fflush(ql_out);
  }
}
template <class T, class P> void ql_answer(const char* id, bool& begun, const T& result, P put) {
  begun = true;
  std::fprintf(ql_out, "{\"id\": \"%s\", \"output\": ", id);
  put(result);
  std::fputs("}\n", ql_out);
}
'''


def _suite_code(suite: str, call: Call) -> str:
    """The detection trait and the case loop of one suite."""
    kinds = [k for _, k in call.args]
    expr = call.expr.format(*(_declval(k) for k in kinds))
    put = f"ql_put_{call.result}"
    uses_rbt = "rbt" in kinds or call.result == "rbt"
    needs = [("ql_quat_io<Q>::value", QUAT_IO)] + ([("ql_rbt_io<Q, R>::value", RBT_IO)] if uses_rbt else [])
    reads = "".join(f"auto a{k} = {_READ[kind]}; " for k, kind in enumerate(kinds))
    missing = "\n".join(f"  else if constexpr (!{trait}) ql_missing({_c_string(text)});" for trait, text in needs)
    return f'''
template <class Q, class R, class = void> struct ql_has_{suite} : std::false_type {{}};
template <class Q, class R> struct ql_has_{suite}<Q, R, std::void_t<decltype({put}({expr}))>> : std::true_type {{}};
template <class Q, class R> void ql_suite_{suite}() {{
  if constexpr ({" && ".join(t for t, _ in needs)} && ql_has_{suite}<Q, R>::value) {{
    ql_each([](const char* id, bool& begun) {{
      {reads}
      const auto result = {call.expr.format(*(f"a{k}" for k in range(len(kinds))))};
      ql_answer(id, begun, result, [](auto r) {{ {put}(r); }});
    }});
  }}
{missing}
  else ql_missing({_c_string(call.signature)});
}}
'''


def _c_string(text: str) -> str:
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"') + '"'


def driver_source(header_names) -> str:
    """The driver's C++ source for a submission whose headers are ``header_names``."""
    lines = ["// The framework's types, declared first so that a submission without rigtform.h still compiles.",
             "class Quat;", "class RigTForm;"]
    lines += [f'#include "{h}"' for h in headers(header_names)]
    body = [_PRELUDE] + [_suite_code(s, c) for s, c in CALLS.items()]
    dispatch = "\n".join(f'  if (!std::strcmp(argv[1], "{s}")) {{ ql_suite_{s}<Quat, RigTForm>(); return 0; }}'
                         for s in CALLS)
    main = f'''
int main(int argc, char** argv) {{
  if (argc != 3 || !(ql_out = fdopen(std::atoi(argv[2]), "w"))) return 2;
{dispatch}
  return 2;  // a suite the grader never asks for (it checks CALLS first)
}}
'''
    return "\n".join(lines) + "\n" + "\n".join(body) + main


def compile_argv(cxx: str) -> list[str]:
    """Compiling the driver (in the submission's folder): a missing definition stays unresolved and
    is bound at its first call (lazily), so it stops only the suite that calls it."""
    # -O0: the compile is most of a submission's time, and the cases are too small to need more.
    return [cxx, "-std=c++17", "-O0", "-I.", "-o", PROGRAM, DRIVER, "-rdynamic", "-Wl,-z,lazy",
            "-Wl,--unresolved-symbols=ignore-all"]


_UNDEFINED = re.compile(r"symbol lookup error: .*?undefined symbol: ([A-Za-z0-9_.$]{1,300})")


def undefined_symbol(log: str) -> str | None:
    """The function a run stopped on because it is declared but defined nowhere, demangled if it can be."""
    m = _UNDEFINED.search(log)
    if not m:
        return None
    name = m.group(1)
    filt = shutil.which("c++filt")
    if filt:
        try:
            name = subprocess.run([filt, name], capture_output=True, text=True, timeout=5).stdout.strip() or name
        except (OSError, subprocess.SubprocessError):
            pass
    return name
