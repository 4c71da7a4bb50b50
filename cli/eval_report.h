// The HTML report of skl eval --html (docs/EVAL.md): one self-contained page (no script, no file
// or address it loads) with a bar chart of success per case (one bar per result when several are
// given), then each failing attempt with its end picture and the generated code.
#pragma once

#include <string>
#include <vector>

#include "engine/eval/eval.h"

namespace skl::cli {

std::string eval_html(const std::vector<const engine::EvalRun*>& runs);

}  // namespace skl::cli
