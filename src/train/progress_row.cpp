#include "nlinkrl/train/progress_row.hpp"

#include <fmt/format.h>

namespace nlinkrl {

const char* ProgressRow::header() {
  return "rollout,timesteps,mean_reward,loss,policy_loss,value_loss,entropy,approx_kl,clip_fraction,"
         "std,cl_level,cl_score,eval_tests,eval_passed,eval_pass,wall_s,steps_per_s";
}

std::string ProgressRow::csv() const {
  return fmt::format("{},{},{:.6f},{:.6g},{:.6g},{:.6g},{:.6g},{:.6g},{:.6g},{:.6g},{:.6g},{:.6f},{},{},{},{:.3f},{:.0f}",
                     rollout, timesteps, mean_reward, losses.loss, losses.policy_loss, losses.value_loss,
                     losses.entropy, losses.approx_kl, losses.clip_fraction, policy_std, cl_level, cl_score,
                     evaluated ? eval_tests : 0, evaluated ? eval_passed : std::string("0"),
                     evaluated ? (eval_pass ? "1" : "0") : "", wall_s, steps_per_s);
}

}  // namespace nlinkrl
