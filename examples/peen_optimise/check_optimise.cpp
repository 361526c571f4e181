// peen_optimise_check: the test of a peen_optimise history.csv against independent values.
//
//   peen_optimise_check HISTORY.csv PARAMETER LOWER UPPER EXPECTED TOLERANCE
//
// Checks that every evaluation's PARAMETER lies in [LOWER, UPPER], that the best feasible
// evaluation's objective is better (larger: the tests maximise) than the first (the start
// point), and that its PARAMETER is within TOLERANCE of EXPECTED (a closed form).
#include <cmath>
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

int main(int argc, char** argv) {
  if (argc != 7) {
    std::cerr << "usage: peen_optimise_check HISTORY.csv PARAMETER LOWER UPPER EXPECTED TOLERANCE\n";
    return 2;
  }
  const double lower = std::stod(argv[3]), upper = std::stod(argv[4]), expected = std::stod(argv[5]),
               tolerance = std::stod(argv[6]);
  std::ifstream in(argv[1]);
  const auto split = [](const std::string& line) {
    std::vector<std::string> f;
    std::stringstream s(line);
    for (std::string x; std::getline(s, x, ',');) f.push_back(x);
    return f;
  };
  std::string line;
  std::getline(in, line);
  const auto header = split(line);
  std::size_t param = header.size(), objective = header.size(), feasible = header.size();
  for (std::size_t i = 0; i < header.size(); ++i) {
    if (header[i] == argv[2]) param = i;
    if (header[i].ends_with("_mean") && objective == header.size()) objective = i;
    if (header[i] == "feasible") feasible = i;
  }
  if (param == header.size() || objective == header.size() || feasible == header.size()) {
    std::cerr << "peen_optimise_check: no column " << argv[2] << ", *_mean or feasible\n";
    return 1;
  }
  std::size_t rows = 0;
  double start = NAN, best = -INFINITY, best_x = NAN;
  while (std::getline(in, line)) {
    const auto f = split(line);
    const double x = std::stod(f.at(param)), y = std::stod(f.at(objective));
    if (!(x >= lower && x <= upper)) {
      std::cerr << "evaluation " << f[0] << ": " << argv[2] << " = " << x << " outside the bounds\n";
      return 1;
    }
    if (rows++ == 0) start = y;
    if (f.at(feasible) == "1" && y > best) best = y, best_x = x;
  }
  std::cout << "peen_optimise_check: " << rows << " evaluations inside [" << lower << ", " << upper
            << "]; start " << start << ", best " << best << " at " << argv[2] << " = " << best_x
            << " (expected " << expected << " +- " << tolerance << ")\n";
  if (!(best > start)) return std::cerr << "no improvement on the start point\n", 1;
  if (!(std::abs(best_x - expected) <= tolerance)) return std::cerr << "best point off the closed form\n", 1;
  return 0;
}
