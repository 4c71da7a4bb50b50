#include "cli/eval_report.h"

#include <cstdio>
#include <set>

#include "sim/pictures.h"

namespace skl::cli {
namespace {

std::string esc(const std::string& s) {
  std::string o;
  for (char c : s) {
    switch (c) {
      case '&': o += "&amp;"; break;
      case '<': o += "&lt;"; break;
      case '>': o += "&gt;"; break;
      case '"': o += "&quot;"; break;
      case '\'': o += "&#39;"; break;
      default: o += c;
    }
  }
  return o;
}

std::string base64(const std::string& in) {
  static const char* k = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  size_t i = 0;
  for (; i + 2 < in.size(); i += 3) {
    unsigned v = (static_cast<unsigned char>(in[i]) << 16) | (static_cast<unsigned char>(in[i + 1]) << 8) | static_cast<unsigned char>(in[i + 2]);
    out += k[v >> 18], out += k[(v >> 12) & 63], out += k[(v >> 6) & 63], out += k[v & 63];
  }
  if (i + 1 == in.size()) {
    unsigned v = static_cast<unsigned char>(in[i]) << 16;
    out += k[v >> 18], out += k[(v >> 12) & 63], out += "==";
  } else if (i + 2 == in.size()) {
    unsigned v = (static_cast<unsigned char>(in[i]) << 16) | (static_cast<unsigned char>(in[i + 1]) << 8);
    out += k[v >> 18], out += k[(v >> 12) & 63], out += k[(v >> 6) & 63], out += '=';
  }
  return out;
}

// The end of an attempt drawn from its final scene, as a data: URI (empty without a scene). Drawn
// here, not read from a path a result file names: a shared result is untrusted.
std::string picture_uri(const format::Scene& scene) {
  if (scene.objects.empty()) return "";
  auto png = sim::encode_png(sim::render(sim::frame_with_arm(scene, sim::home_joints()), sim::View::perspective));
  if (!png) return "";
  return "data:image/png;base64," + base64(std::string(png->begin(), png->end()));
}

std::string pct(double r) {
  char b[16];
  std::snprintf(b, sizeof b, "%.0f%%", r * 100);
  return b;
}

std::string label(const engine::EvalRun& r) {
  std::string m = r.mode == "solutions" ? "solutions" : (r.model.empty() ? "(no model)" : r.model);
  return m + (r.library ? " + library " + r.library_rev + "@" + r.library_commit.substr(0, 7) : ", primitives only");
}

// Distinct hues; past these, results are told apart by their order in the legend.
const char* k_colours[] = {"#3b6ea8", "#d9822b", "#4f9a5b", "#a24c8f", "#7a6f2a", "#5b5b5b", "#c23b3b", "#2a8c8c"};

}  // namespace

std::string eval_html(const std::vector<const engine::EvalRun*>& runs) {
  std::string h =
      "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">\n<title>skl eval: " + esc(runs.front()->suite) +
      "</title>\n<style>body{font:14px/1.4 sans-serif;margin:2em;max-width:70em;color:#222}"
      "table{border-collapse:collapse}td,th{padding:2px 8px;text-align:left}tr:nth-child(even){background:#f4f4f4}"
      "pre{background:#f6f6f6;padding:8px;overflow:auto;font-size:12px}.fail{border-top:1px solid #ccc;margin-top:1.5em}"
      "img{max-width:480px;border:1px solid #ddd}.key span{display:inline-block;width:12px;height:12px;margin:0 4px 0 12px}"
      "</style></head><body>\n<h1>skl eval: suite " + esc(runs.front()->suite) + "</h1>\n<table>\n"
      "<tr><th></th><th>model and library</th><th>success</th><th>95% interval</th><th>attempts</th><th>suite sha256</th></tr>\n";
  for (size_t k = 0; k < runs.size(); ++k) {
    const auto& r = *runs[k];
    h += "<tr><td><span style=\"display:inline-block;width:12px;height:12px;background:" + std::string(k_colours[k % 8]) +
         "\"></span></td><td>" + esc(label(r)) + "</td><td>" + pct(r.total.rate) + "</td><td>" + pct(r.total.lo) + " – " +
         pct(r.total.hi) + "</td><td>" + std::to_string(r.total.passed) + " of " + std::to_string(r.total.attempts) +
         (r.interrupted ? " (interrupted)" : "") + "</td><td><code>" + esc(r.suite_hash.substr(0, 12)) + "</code></td></tr>\n";
  }
  h += "</table>\n";
  // The chart: one row per case, one bar per result.
  std::vector<std::string> ids;
  std::set<std::string> seen;
  for (const auto* r : runs)
    for (const auto& c : r->cases)
      if (seen.insert(c.id).second) ids.push_back(c.id);
  const int bar = 12, gap = 8, left = 230, width = 420;
  const int row = bar * static_cast<int>(runs.size()) + gap;
  const int height = row * static_cast<int>(ids.size()) + 30;
  h += "<h2>Success per case</h2>\n<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" + std::to_string(left + width + 60) +
       "\" height=\"" + std::to_string(height) + "\" role=\"img\" aria-label=\"success rate per case\">\n";
  for (int t = 0; t <= 4; ++t) {
    int x = left + width * t / 4;
    h += "<line x1=\"" + std::to_string(x) + "\" y1=\"0\" x2=\"" + std::to_string(x) + "\" y2=\"" + std::to_string(height - 20) +
         "\" stroke=\"#ddd\"/><text x=\"" + std::to_string(x) + "\" y=\"" + std::to_string(height - 6) +
         "\" font-size=\"11\" text-anchor=\"middle\">" + std::to_string(25 * t) + "%</text>\n";
  }
  for (size_t i = 0; i < ids.size(); ++i) {
    int y0 = static_cast<int>(i) * row;
    h += "<text x=\"" + std::to_string(left - 6) + "\" y=\"" + std::to_string(y0 + row / 2 + 2) +
         "\" font-size=\"12\" text-anchor=\"end\">" + esc(ids[i]) + "</text>\n";
    for (size_t k = 0; k < runs.size(); ++k)
      for (const auto& c : runs[k]->cases)
        if (c.id == ids[i]) {
          int w = static_cast<int>(c.rate * width + 0.5);
          h += "<rect x=\"" + std::to_string(left) + "\" y=\"" + std::to_string(y0 + static_cast<int>(k) * bar) + "\" width=\"" +
               std::to_string(std::max(w, 1)) + "\" height=\"" + std::to_string(bar - 2) + "\" fill=\"" + k_colours[k % 8] +
               "\"><title>" + esc(c.id + ": " + std::to_string(c.passed) + " of " + std::to_string(c.attempts)) + "</title></rect>\n";
        }
  }
  h += "</svg>\n";
  // The failing attempts.
  h += "<h2>Failing attempts</h2>\n";
  int failing = 0;
  for (size_t k = 0; k < runs.size(); ++k)
    for (const auto& a : runs[k]->attempts) {
      if (a.outcome == "pass") continue;
      ++failing;
      std::string instruction;
      for (const auto& c : runs[k]->cases)
        if (c.id == a.case_id) instruction = c.instruction;
      h += "<div class=\"fail\"><h3>" + esc(a.case_id) + ", seed " + std::to_string(a.seed) + " — " + esc(a.outcome) +
           (runs.size() > 1 ? " (" + esc(label(*runs[k])) + ")" : "") + "</h3>\n<p>" + esc(instruction) + "</p>\n<p>" +
           esc(a.reason) + "</p>\n";
      for (const auto& c : a.checks)
        h += std::string("<div>") + (c.ok ? "✓ " : "✗ ") + "<code>" + esc(c.expr) + "</code>: " + esc(c.text) + "</div>\n";
      if (std::string uri = picture_uri(a.final_scene); !uri.empty())
        h += "<p><img alt=\"the end of the rollout\" src=\"" + uri + "\"></p>\n";
      if (!a.error.empty()) h += "<pre>" + esc(a.error) + "</pre>\n";
      h += "<pre>" + esc(a.code) + "</pre></div>\n";
    }
  if (failing == 0) h += "<p>None.</p>\n";
  h += "<p><small>skl " + esc(runs.front()->skl_version) + "; suite " + esc(runs.front()->suite_origin) + "</small></p>\n</body></html>\n";
  return h;
}

}  // namespace skl::cli
