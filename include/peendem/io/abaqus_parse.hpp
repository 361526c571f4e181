// peendem/io/abaqus_parse.hpp: a small reader for the parts of an Abaqus / CalculiX input deck
// that peendem writes or needs from a user's file: *NODE, *ELEMENT, *NSET, *ELSET, *STEP,
// *STATIC, *CLOAD, *END STEP. Other keywords are recorded by name and skipped. SI units are not
// assumed: numbers are read as written.
//
// Deck rules followed (Abaqus Keywords Reference, "Input syntax rules"): a line starting with
// "**" is a comment; "*KEYWORD, PARAM=VALUE, ..." starts a block; keywords, parameters and set
// names are case-insensitive (stored upper-case here); a data line ending with a comma continues
// on the next line (long *ELEMENT records). *INCLUDE is not followed.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <cctype>
#include <charconv>
#include <istream>
#include <map>
#include <string>
#include <string_view>
#include <vector>

#include "peendem/core/error.hpp"

namespace peendem {

/// A deck line that does not parse: the message names the line number and the text.
class abaqus_parse_error : public std::runtime_error {
public:
  using std::runtime_error::runtime_error;
};

struct AbaqusElement {
  long id = 0;
  std::string type;         ///< e.g. "C3D8"
  std::vector<long> nodes;  ///< connectivity as written
};

/// One *CLOAD data line: a node number or a node-set name, a degree of freedom, a value.
struct AbaqusCload {
  long node = 0;         ///< 0 when the line names a set
  std::string node_set;  ///< empty when the line names a node
  int dof = 0;
  double value = 0.0;
};

struct AbaqusStep {
  bool nlgeom = false;
  std::vector<std::string> procedures;  ///< e.g. {"STATIC"}
  std::vector<double> static_data;      ///< the *STATIC data line (increment, period, ...)
  bool cload_op_new = false;            ///< some *CLOAD in the step had OP=NEW
  std::vector<AbaqusCload> cloads;      ///< in file order
  std::vector<std::string> keywords;    ///< every keyword inside the step, in order
};

struct AbaqusDeck {
  std::map<long, Eigen::Vector3d> nodes;
  std::vector<AbaqusElement> elements;
  std::map<std::string, std::vector<long>> node_sets;
  std::map<std::string, std::vector<long>> element_sets;
  std::vector<AbaqusStep> steps;
  std::vector<std::string> model_keywords;  ///< keywords before the first *STEP, in order
};

namespace detail {

inline std::string upper(std::string_view text) {
  std::string out(text);
  for (char& c : out) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  return out;
}

inline std::string_view trim(std::string_view text) {
  const auto space = [](char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\n'; };
  while (!text.empty() && space(text.front())) text.remove_prefix(1);
  while (!text.empty() && space(text.back())) text.remove_suffix(1);
  return text;
}

inline std::vector<std::string_view> split_commas(std::string_view text) {
  std::vector<std::string_view> fields;
  std::size_t start = 0;
  for (std::size_t i = 0; i <= text.size(); ++i)
    if (i == text.size() || text[i] == ',') {
      fields.push_back(trim(text.substr(start, i - start)));
      start = i + 1;
    }
  return fields;
}

struct KeywordLine {
  std::string name;                          ///< upper-case, without '*'
  std::map<std::string, std::string> params;  ///< upper-case keys and values; flags map to ""
};

inline KeywordLine parse_keyword_line(std::string_view line) {
  const auto fields = split_commas(line.substr(1));
  KeywordLine k;
  k.name = upper(fields.front());
  for (std::size_t i = 1; i < fields.size(); ++i) {
    if (fields[i].empty()) continue;
    const auto eq = fields[i].find('=');
    if (eq == std::string_view::npos)
      k.params[upper(fields[i])] = "";
    else
      k.params[upper(trim(fields[i].substr(0, eq)))] = upper(trim(fields[i].substr(eq + 1)));
  }
  return k;
}

[[noreturn]] inline void throw_parse(long line_number, std::string_view what, std::string_view line) {
  throw abaqus_parse_error("Abaqus input line " + std::to_string(line_number) + ": " +
                           std::string(what) + ": \"" + std::string(line) + "\"");
}

inline bool parse_long(std::string_view text, long& value) {
  if (!text.empty() && text.front() == '+') text.remove_prefix(1);
  const auto r = std::from_chars(text.data(), text.data() + text.size(), value);
  return r.ec == std::errc() && r.ptr == text.data() + text.size();
}

/// Reads "1.5", "-2e3", "+0.1E+09", "3." and Fortran's "1.0D+00".
inline bool parse_double(std::string_view text, double& value) {
  if (!text.empty() && text.front() == '+') text.remove_prefix(1);
  std::string s(text);
  for (char& c : s)
    if (c == 'd' || c == 'D') c = 'e';
  const auto r = std::from_chars(s.data(), s.data() + s.size(), value);
  return !s.empty() && r.ec == std::errc() && r.ptr == s.data() + s.size();
}

}  // namespace detail

/// Reads a deck. Throws `abaqus_parse_error` on a malformed data line of a block it reads.
inline AbaqusDeck parse_abaqus_input(std::istream& in) {
  AbaqusDeck deck;
  AbaqusStep* step = nullptr;
  detail::KeywordLine block;  // the current block's keyword
  std::string element_type, set_name;
  bool generate = false;
  std::string line, pending;  // pending: a data record continued over lines
  long line_number = 0, record_line = 0;

  const auto data_record = [&](std::string_view record) {
    const auto f = detail::split_commas(record);
    const auto number = [&](std::size_t i) {
      long v = 0;
      if (i >= f.size() || !detail::parse_long(f[i], v))
        detail::throw_parse(record_line, "expected an integer in field " + std::to_string(i + 1),
                            record);
      return v;
    };
    const auto real = [&](std::size_t i) {
      double v = 0;
      if (i >= f.size() || !detail::parse_double(f[i], v))
        detail::throw_parse(record_line, "expected a number in field " + std::to_string(i + 1),
                            record);
      return v;
    };
    if (block.name == "NODE") {
      const long id = number(0);
      Eigen::Vector3d x = Eigen::Vector3d::Zero();
      for (std::size_t i = 1; i < std::min<std::size_t>(f.size(), 4); ++i)
        if (!f[i].empty()) x[static_cast<int>(i - 1)] = real(i);
      deck.nodes[id] = x;
      if (!set_name.empty()) deck.node_sets[set_name].push_back(id);
    } else if (block.name == "ELEMENT") {
      AbaqusElement e{number(0), element_type, {}};
      for (std::size_t i = 1; i < f.size(); ++i)
        if (!f[i].empty()) e.nodes.push_back(number(i));
      if (!set_name.empty()) deck.element_sets[set_name].push_back(e.id);
      deck.elements.push_back(std::move(e));
    } else if (block.name == "NSET" || block.name == "ELSET") {
      auto& sets = block.name == "NSET" ? deck.node_sets : deck.element_sets;
      auto& members = sets[set_name];
      if (generate) {
        const long first = number(0), last = number(1);
        const long increment = f.size() > 2 && !f[2].empty() ? number(2) : 1;
        if (increment <= 0) detail::throw_parse(record_line, "GENERATE increment <= 0", record);
        for (long id = first; id <= last; id += increment) members.push_back(id);
        return;
      }
      for (std::string_view field : f) {
        if (field.empty()) continue;
        long id = 0;
        if (detail::parse_long(field, id)) {
          members.push_back(id);
        } else {  // a set name: its members (sets must be defined before use)
          const auto it = sets.find(detail::upper(field));
          if (it == sets.end()) detail::throw_parse(record_line, "unknown set", record);
          const std::vector<long> copy = it->second;
          members.insert(members.end(), copy.begin(), copy.end());
        }
      }
    } else if (block.name == "CLOAD" && step) {
      AbaqusCload c;
      if (f.empty() || f[0].empty()) detail::throw_parse(record_line, "empty *CLOAD line", record);
      if (!detail::parse_long(f[0], c.node)) c.node_set = detail::upper(f[0]);
      c.dof = static_cast<int>(number(1));
      c.value = real(2);
      step->cloads.push_back(std::move(c));
    } else if (block.name == "STATIC" && step) {
      for (std::size_t i = 0; i < f.size(); ++i)
        if (!f[i].empty()) step->static_data.push_back(real(i));
    }
  };

  while (std::getline(in, line)) {
    ++line_number;
    const std::string_view text = detail::trim(line);
    if (text.empty() || text.starts_with("**")) continue;
    if (text.front() == '*') {
      if (!pending.empty()) detail::throw_parse(line_number, "unfinished data record", pending);
      block = detail::parse_keyword_line(text);
      set_name.clear();
      element_type.clear();
      generate = block.params.contains("GENERATE");
      if (block.name == "NODE") {
        if (block.params.contains("NSET")) set_name = block.params["NSET"];
      } else if (block.name == "ELEMENT") {
        element_type = block.params["TYPE"];
        if (block.params.contains("ELSET")) set_name = block.params["ELSET"];
      } else if (block.name == "NSET") {
        set_name = block.params["NSET"];
        if (set_name.empty()) detail::throw_parse(line_number, "*NSET without NSET=", text);
        deck.node_sets[set_name];  // an empty set still exists
      } else if (block.name == "ELSET") {
        set_name = block.params["ELSET"];
        if (set_name.empty()) detail::throw_parse(line_number, "*ELSET without ELSET=", text);
        deck.element_sets[set_name];
      } else if (block.name == "STEP") {
        if (step) detail::throw_parse(line_number, "*STEP inside a step", text);
        deck.steps.emplace_back();
        step = &deck.steps.back();
        step->nlgeom = block.params.contains("NLGEOM") && block.params["NLGEOM"] != "NO";
      } else if (block.name == "END STEP") {
        if (!step) detail::throw_parse(line_number, "*END STEP outside a step", text);
        step = nullptr;
      } else if (step && block.name == "STATIC") {
        step->procedures.push_back("STATIC");
      } else if (step && block.name == "CLOAD") {
        if (block.params.contains("OP") && block.params["OP"] == "NEW") step->cload_op_new = true;
      }
      if (step && block.name != "STEP")
        step->keywords.push_back(block.name);
      else if (!step && deck.steps.empty() && block.name != "END STEP")
        deck.model_keywords.push_back(block.name);
      continue;
    }
    if (pending.empty()) record_line = line_number;
    pending += text;
    if (text.back() == ',' && block.name == "ELEMENT") continue;  // continued record
    data_record(pending);
    pending.clear();
  }
  if (!pending.empty()) detail::throw_parse(record_line, "unfinished data record", pending);
  if (step) throw abaqus_parse_error("Abaqus input: *STEP without *END STEP at end of file");
  return deck;
}

}  // namespace peendem
