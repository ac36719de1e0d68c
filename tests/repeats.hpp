// How often a test repeats one code path: trainings under several BLAS kernels, rounds of
// SIGKILL and resume. The sanitized build (tools/sanitize.sh, NLINKRL_SANITIZE) runs each
// repetition about 10x slower (a 1-link training: 91 s against 8.3 s) and reaches no code
// the first few did not, so it runs fewer; the normal build's pass of tools/test.sh runs the
// full count.
#pragma once

namespace nlinkrl::test {

#ifdef NLINKRL_TEST_SANITIZED
inline constexpr bool kSanitized = true;
#else
inline constexpr bool kSanitized = false;
#endif

constexpr int repeats(int full, int sanitized) { return kSanitized ? sanitized : full; }

}  // namespace nlinkrl::test
