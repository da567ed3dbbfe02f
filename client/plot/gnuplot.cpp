// From a Figure (figure.h) to gnuplot: which kind's figure a document gets
// (build), the script (terminal by format, multiplot layout, one block per
// panel) and running gnuplot on it as a child process (render). The public
// entry points of plot.h other than governing_margins (plot_synthesis.cpp) and
// read_result_document (figure.cpp). Calls figure.h, the plot_<kind>.cpp
// figures, POSIX (posix_spawnp, waitpid) and core/errors.h.
#include "plot/plot.h"
#include "plot/figure.h"

#include <fcntl.h>
#include <spawn.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "core/errors.h"

extern char** environ;

namespace ase::plot {

using detail::Curve;
using detail::Figure;
using detail::Panel;

namespace {

// The inside of a gnuplot double-quoted string.
std::string quote(const std::string& s) {
  std::string out;
  for (char c : s) {
    if (c == '"' || c == '\\') out += '\\';
    out += (c == '\n' || c == '\r') ? ' ' : c;
  }
  return out;
}

void build(const nlohmann::json& r, Figure& f) {
  if (!r.is_object() || !r.contains("job") || !r["job"].is_string()) {
    throw InvalidInput("plot: not a result document (no \"job\" kind; expected the --json output of sweep, reduce, "
                       "analyze, synthesize or study)");
  }
  const std::string kind = r["job"].get<std::string>();
  if (kind == "reduce") {
    detail::reduce_figure(r, f);
  } else if (kind == "sweep") {
    detail::sweep_figure(r, f);
  } else if (kind == "analyze") {
    detail::analyze_figure(r, f);
  } else if (kind == "synthesize") {
    detail::synthesize_figure(r, f);
  } else if (kind == "study") {
    detail::study_figure(r, f);
  } else {
    throw InvalidInput("plot: unknown job kind '" + kind +
                       "' (plots exist for sweep, reduce, analyze, synthesize, study)");
  }
}

void write_panel(std::ostream& s, const Panel& p) {
  s << "\n# panel: " << p.name << "\n"
    << "unset logscale; unset arrow; unset label; unset object; unset colorbox; unset xzeroaxis\n"
    << "set autoscale; set offsets 0, 0, 0, 0; set format x \"% h\"; set format y \"% h\"; set size noratio\n"
    << "set xtics autofreq; set ytics mirror autofreq; unset y2tics; unset y2label\n"
    << "set key default; set key box opaque; set grid lc rgb \"#d0d0d0\"\n"
    << "set title \"" << quote(p.title) << "\"\n"
    << "set xlabel \"" << quote(p.xlabel) << "\"\n"
    << "set ylabel \"" << quote(p.ylabel) << "\"\n";
  if (p.logx) s << "set logscale x; set format x \"10^{%L}\"\n";
  if (p.logy) s << "set logscale y; set format y \"10^{%L}\"\n";
  if (p.square) s << "set size ratio -1\n";
  for (const std::string& c : p.settings) s << c << "\n";
  if (p.curves.empty()) {
    s << "unset logscale; unset colorbox; set xrange [0:1]; set yrange [0:1]; unset key\n"
      << "set label 1 \"" << quote(p.empty_note) << "\" at 0.5, 0.5 center noenhanced\n"
      << "plot 2 notitle\n";
    return;
  }
  s << "plot ";
  for (size_t i = 0; i < p.curves.size(); ++i) {
    const Curve& c = p.curves[i];
    s << (i ? ", \\\n     " : "") << c.block << " using " << c.columns << " with " << c.style << " "
      << (c.title.empty() ? std::string("notitle") : "title \"" + quote(c.title) + "\"");
  }
  s << "\n";
}

}  // namespace

Format format_of(const std::string& path) {
  const auto dot = path.find_last_of('.');
  std::string ext = dot == std::string::npos ? "" : path.substr(dot + 1);
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
  if (ext == "svg") return Format::kSvg;
  if (ext == "png") return Format::kPng;
  if (ext == "pdf") return Format::kPdf;
  throw InvalidInput("plot: cannot tell the figure format of '" + path + "' (extension '" + ext +
                     "'; use .svg, .png or .pdf)");
}

std::vector<std::string> panel_names(const nlohmann::json& result) {
  Figure f;
  build(result, f);
  std::vector<std::string> names;
  for (const Panel& p : f.panels) names.push_back(p.name);
  return names;
}

std::string gnuplot_script(const nlohmann::json& result, const std::string& out_path, const PlotOptions& o) {
  const Format format = format_of(out_path);
  Figure f;
  build(result, f);
  if (!o.panel.empty()) {
    std::string names;
    for (const Panel& p : f.panels) names += (names.empty() ? "" : ", ") + p.name;
    const auto it = std::find_if(f.panels.begin(), f.panels.end(), [&](const Panel& p) { return p.name == o.panel; });
    if (it == f.panels.end()) {
      throw InvalidInput("plot: no panel '" + o.panel + "' in a " + result["job"].get<std::string>() +
                         " figure (panels: " + names + ")");
    }
    const Panel chosen = *it;
    f.panels = {chosen};
  }
  const int n = static_cast<int>(f.panels.size());
  const int rows = n <= 3 ? 1 : 2;
  const int cols = (n + rows - 1) / rows;
  const int panel_w = cols >= 4 ? 450 : cols == 2 ? 640 : 540;
  const int width = o.width > 0 ? o.width : panel_w * cols;
  const int height = o.height > 0 ? o.height : 440 * rows + 40;
  std::ostringstream s;
  s << "# ase-client plot: " << f.title << "\n"
    << "# Redraw with: gnuplot THIS_FILE (the data are inline below).\n"
    << "set encoding utf8\n";
  switch (format) {
    case Format::kSvg:
      s << "set terminal svg size " << width << "," << height
        << " dynamic enhanced font \"DejaVu Sans,11\" background rgb \"white\"\n";
      break;
    case Format::kPng:
      s << "set terminal pngcairo size " << width << "," << height
        << " enhanced font \"DejaVu Sans,10\" background rgb \"white\"\n";
      break;
    case Format::kPdf:
      s << "set terminal pdfcairo size " << width / 100.0 << "in," << height / 100.0
        << "in enhanced font \"DejaVu Sans,9\"\n";
      break;
  }
  s << "set output \"" << quote(out_path) << "\"\n" << f.data_text();
  s << "set multiplot layout " << rows << "," << cols << " title \"" << quote(f.title)
    << "\" noenhanced font \",12\"\n";
  for (const Panel& p : f.panels) write_panel(s, p);
  s << "unset multiplot\nset output\n";
  return s.str();
}

void render(const std::string& script, const std::string& out_path) {
  char script_path[] = "/tmp/ase-plot-XXXXXX";
  const int fd = mkstemp(script_path);
  if (fd < 0) throw std::runtime_error("plot: cannot create a temporary script file in /tmp");
  char err_path[] = "/tmp/ase-plot-err-XXXXXX";
  const int efd = mkstemp(err_path);
  if (efd < 0) {
    close(fd);
    unlink(script_path);
    throw std::runtime_error("plot: cannot create a temporary file in /tmp");
  }
  const bool written = ::write(fd, script.data(), script.size()) == static_cast<ssize_t>(script.size());
  close(fd);
  struct Cleanup {
    const char* a;
    const char* b;
    int fd;
    ~Cleanup() {
      close(fd);
      unlink(a);
      unlink(b);
    }
  } cleanup{script_path, err_path, efd};
  if (!written) throw std::runtime_error("plot: cannot write the script to " + std::string(script_path));
  unlink(out_path.c_str());  // a failed render must not leave an old figure behind

  const char* env = std::getenv("ASE_GNUPLOT");
  const std::string program = env && *env ? env : "gnuplot";
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_adddup2(&actions, efd, 1);
  posix_spawn_file_actions_adddup2(&actions, efd, 2);
  std::vector<char*> argv = {const_cast<char*>(program.c_str()), script_path, nullptr};
  pid_t pid = 0;
  const int rc = posix_spawnp(&pid, program.c_str(), &actions, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  if (rc != 0) {
    throw std::runtime_error("plot: cannot run '" + program + "' (" + std::string(std::strerror(rc)) +
                             "); install gnuplot (Debian: apt-get install gnuplot-nox) or set ASE_GNUPLOT");
  }
  int status = 0;
  while (waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  std::ifstream ef(err_path);
  std::stringstream errors;
  errors << ef.rdbuf();
  const bool ok = WIFEXITED(status) && WEXITSTATUS(status) == 0;
  struct stat st {};
  if (!ok) {
    throw std::runtime_error("plot: " + program + " failed (" +
                             (WIFEXITED(status) ? "exit " + std::to_string(WEXITSTATUS(status))
                                                : "signal " + std::to_string(WTERMSIG(status))) +
                             "): " + errors.str());
  }
  if (stat(out_path.c_str(), &st) != 0 || st.st_size == 0) {
    throw std::runtime_error("plot: " + program + " wrote no figure to " + out_path + " " + errors.str());
  }
}

std::vector<std::string> plot_result(const nlohmann::json& result, const std::string& out_path,
                                     const PlotOptions& options) {
  render(gnuplot_script(result, out_path, options), out_path);
  if (!options.panel.empty()) return {options.panel};
  return panel_names(result);
}

}  // namespace ase::plot
