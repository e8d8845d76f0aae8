#include "driver/run/guard_words.hpp"

namespace jamdem {

std::string guard_message(const GuardFailure& f) {
  const std::string& k = f.kind;
  const char* advice = "";
  if (k == "non-finite")
    advice = " (jamdem check SCENE lists the stability limits of run.dt)";
  else if (k == "overlap")
    advice = " (the limit is --max-overlap)";
  else if (k == "step")
    advice = " (the limit is --max-step, a fraction of run.skin)";
  else if (k == "history")
    advice = " (the limit is --max-history-mib)";
  else if (k == "oscillation")
    advice =
        "; use a smaller run.dt or another run.integrator or run.adams_order (jamdem check on the packing "
        "lists the limits)";
  return f.message + advice;
}

}  // namespace jamdem
