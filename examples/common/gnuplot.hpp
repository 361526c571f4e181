// examples/common/gnuplot.hpp: write a gnuplot script next to its data and run it when gnuplot
// is on PATH, so the programs make PNGs where they can and leave re-runnable scripts where they
// cannot. POSIX only (std::system through /bin/sh).
#pragma once

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <string>

namespace peendem_examples {

inline bool gnuplot_available() {
  return std::system("command -v gnuplot >/dev/null 2>&1") == 0;
}

/// The terminal lines every script starts with: pngcairo when gnuplot has it, else libgd png.
inline std::string gnuplot_png_terminal(const std::string& png, int width = 800, int height = 560) {
  const std::string size = std::to_string(width) + "," + std::to_string(height);
  return "if (strstrt(GPVAL_TERMINALS, 'pngcairo') > 0) {\n"
         "  set terminal pngcairo size " + size + " noenhanced font 'Sans,10'\n"
         "} else {\n"
         "  set terminal png size " + size + " noenhanced\n"
         "}\n"
         "set output '" + png + "'\n"
         "set datafile separator ','\n";
}

/// Writes DIR/NAME.gp (file names inside are relative to DIR) and, when `run` holds, runs
/// gnuplot on it in DIR (its messages go to DIR/NAME.gp.log). True when gnuplot ran and exited 0.
inline bool write_and_run_gnuplot(const std::filesystem::path& dir, const std::string& name,
                                  const std::string& script, bool run) {
  const std::filesystem::path file = dir / (name + ".gp");
  {
    std::ofstream out(file);
    out << script;
    if (!out) throw std::runtime_error("cannot write " + file.string());
  }
  if (!run) return false;
  std::string quoted = "'";  // single quotes keep the path literal; a quote becomes '\''
  for (char c : std::filesystem::absolute(dir).string())
    quoted += c == '\'' ? std::string("'\\''") : std::string(1, c);
  quoted += "'";
  const std::string shell = "cd " + quoted + " && gnuplot '" + name + ".gp' > '" + name +
                            ".gp.log' 2>&1";
  return std::system(shell.c_str()) == 0;
}

}  // namespace peendem_examples
