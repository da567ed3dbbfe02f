#include "cli/cli_support.h"

#include <algorithm>
#include <cctype>
#include <iostream>
#include <vector>

namespace ase::cli {

namespace {

size_t edit_distance(const std::string& a, const std::string& b) {
  std::vector<size_t> prev(b.size() + 1), cur(b.size() + 1);
  for (size_t j = 0; j <= b.size(); ++j) prev[j] = j;
  for (size_t i = 1; i <= a.size(); ++i) {
    cur[0] = i;
    for (size_t j = 1; j <= b.size(); ++j) {
      cur[j] = std::min({prev[j] + 1, cur[j - 1] + 1, prev[j - 1] + (a[i - 1] == b[j - 1] ? 0 : 1)});
    }
    std::swap(prev, cur);
  }
  return prev[b.size()];
}

// The deepest subcommand that was given on the command line.
const CLI::App* selected(const CLI::App& app) {
  const CLI::App* at = &app;
  for (;;) {
    const auto subs = at->get_subcommands();
    if (subs.empty()) return at;
    at = subs.front();
  }
}

std::vector<std::string> option_names(const CLI::App& app) {
  std::vector<std::string> names;
  for (const CLI::App* a = &app; a != nullptr; a = a->get_parent()) {
    for (const CLI::Option* o : a->get_options()) {
      for (const std::string& n : o->get_lnames()) names.push_back("--" + n);
    }
  }
  return names;
}

std::string program_and_command(const CLI::App& app) {
  std::string name;
  for (const CLI::App* a = &app; a != nullptr; a = a->get_parent()) {
    name = a->get_name() + (name.empty() ? "" : " " + name);
  }
  return name;
}

}  // namespace

std::string with_flags(const std::string& message) {
  static const std::pair<const char*, const char*> kFlags[] = {
      {"SynthesizeJob::order", "--order"},
      {"SynthesizeJob::design_q", "--design-q"},
      {"SynthesizeJob::key_states", "--key-states"},
      {"ReduceJob::path", "--path"},
      {"BalancedTruncationOptions::alpha", "--alpha"},
      {"options.order", "--order"},
      {"options.hsv_tol", "--hsv-tol"},
      {"options.error_bound", "--error-bound"},
      {"options.marginal_tol", "--marginal-tol"},
  };
  std::string out = message;
  for (const auto& [field, flag] : kFlags) {
    const std::string f = field;
    for (size_t at = out.find(f); at != std::string::npos; at = out.find(f, at + 1)) {
      const size_t end = at + f.size();
      // Whole field names only ("options.order" inside "options.order_x" is not it).
      if (end < out.size() && (std::isalnum(static_cast<unsigned char>(out[end])) || out[end] == '_')) continue;
      const std::string note = std::string(" (") + flag + ")";
      if (out.compare(end, note.size(), note) == 0) continue;
      out.insert(end, note);
    }
  }
  return out;
}

std::string closest(const std::string& word, const std::vector<std::string>& candidates) {
  std::string best;
  size_t best_d = std::max<size_t>(2, word.size() / 3) + 1;
  for (const std::string& c : candidates) {
    const size_t d = edit_distance(word, c);
    if (d < best_d) {
      best_d = d;
      best = c;
    }
  }
  return best;
}

int report_parse_error(const CLI::App& app, const CLI::ParseError& e) {
  const CLI::App* at = selected(app);
  if (dynamic_cast<const CLI::CallForHelp*>(&e) != nullptr ||
      dynamic_cast<const CLI::CallForAllHelp*>(&e) != nullptr) {
    std::cout << at->help();
    return kExitOk;
  }
  const std::string who = program_and_command(*at);
  // Unexpected words: the subcommand's own, and those it passed up to the
  // program (fallthrough), without repeats.
  std::vector<std::string> extras = at->remaining();
  for (const std::string& w : app.remaining(true)) {
    if (std::find(extras.begin(), extras.end(), w) == extras.end()) extras.push_back(w);
  }
  if (at == &app && !extras.empty() && extras.front().rfind("-", 0) != 0) {
    std::cerr << who << ": unknown command '" << extras.front() << "'\n";
  } else {
    std::cerr << who << ": " << e.what() << "\n";
  }
  // Unknown options or commands: suggest the nearest known one.
  for (const std::string& extra : extras) {
    std::string hint;
    if (extra.rfind("--", 0) == 0) {
      hint = closest(extra.substr(0, extra.find('=')), option_names(*at));
    } else if (at == &app) {
      std::vector<std::string> commands;
      for (const CLI::App* s : app.get_subcommands([](const CLI::App*) { return true; })) {
        commands.push_back(s->get_name());
      }
      hint = closest(extra, commands);
    }
    if (!hint.empty()) std::cerr << who << ": did you mean " << hint << " (not " << extra << ")?\n";
  }
  std::cerr << "run '" << who << " --help' for the options\n";
  return kExitUsage;
}

}  // namespace ase::cli
