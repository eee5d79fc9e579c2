// String keys and INI files <-> RtabmapOptions: the one place where text meets the options
// structs (style guide section 3), with the --print-options dump and the deprecated-key table.
#pragma once

#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "engram/export.hpp"
#include "engram/rtabmap.hpp"

namespace engram {

/// One option of RtabmapOptions as text.
///
/// Keys are "section.field": the section is the RtabmapOptions member (features, dictionary,
/// memory, bayes, loop) and the field the struct member's name ("memory.stm_size"). The
/// command-line name is "--" + the field with '_' replaced by '-' ("--stm-size"), or
/// "--section-field" when two sections share a field name, so that every name is unique.
///
/// Value syntax: integers and numbers in C syntax; booleans "true" / "false"; enums by their
/// toString() names (feature type "orb|gftt_orb|sift", dictionary strategy
/// "kdtree|lsh|brute_force", likelihood "tf_idf|similarity"); lists of numbers (the Bayes
/// prediction coefficients) separated by commas and/or spaces. Numbers are written with as
/// many digits as needed to read back the exact same double (at most max_digits10).
struct ENGRAM_EXPORT OptionInfo {
  std::string key;                ///< "memory.stm_size".
  std::string command_line_name;  ///< "--stm-size".
  std::string value;              ///< The current value as text ("10").
  std::string description;        ///< One line: meaning, unit, valid range.
  std::string type;               ///< "integer", "number", "true|false", "orb|gftt_orb|sift", ...
  std::string default_value;      ///< The documented default as text (RtabmapOptions{}'s value).
};

/// Every option of RtabmapOptions in a fixed order (by section, then field order of the
/// struct), with its value in `options`.
ENGRAM_EXPORT std::vector<OptionInfo> describeOptions(const RtabmapOptions& options = {});

/// The option named `name` (key, command-line name with or without dashes, or deprecated
/// alias, as setOption accepts), with its value in `options`; std::nullopt when unknown.
ENGRAM_EXPORT std::optional<OptionInfo> findOption(std::string_view name,
                                                   const RtabmapOptions& options = {});

/// Sets one option from text. `key` is the key ("memory.stm_size"), the command-line name with
/// or without its leading dashes ("stm-size", "--stm-size"), or a deprecated / RTAB-Map-style
/// alias ("Mem/STMSize", see the rename table in options_io.cpp). Throws InvalidOptionsError
/// naming the key and the value when the key is unknown or the value cannot be parsed as the
/// option's type; `options` is then unchanged. Does not validate ranges: call
/// options.validate() (or requireValid) once every option is set.
ENGRAM_EXPORT void setOption(RtabmapOptions& options, std::string_view key, std::string_view value);

/// Reads an INI file over `base`. Syntax, one statement a line:
///   [section]              following "field = value" lines set "section.field";
///   section.field = value  a dotted key (before any header, or inside any section);
///   Mem/STMSize = 10       a deprecated alias (anywhere);
///   # or ; comments        whole lines, or the rest of a line after the value.
/// Blank lines are ignored and spaces around names and values are trimmed.
/// Throws IoError when the file cannot be read; ParseError with the file and 1-based line for
/// bad syntax, an unknown section, an unknown key or an unparsable value; and
/// InvalidOptionsError when the resulting options fail validate().
ENGRAM_EXPORT RtabmapOptions readOptionsIni(const std::string& path, RtabmapOptions base = {});

/// Writes formatOptions(options) to `path`; readOptionsIni gives back exactly `options`
/// (doubles are written with enough digits to round-trip). Throws IoError on failure.
ENGRAM_EXPORT void writeOptionsIni(const RtabmapOptions& options, const std::string& path);

/// All options as INI text: one [section] per struct, each option preceded by a comment with
/// its description, command-line name, type and default. This is the --print-options dump and
/// a valid input of readOptionsIni.
ENGRAM_EXPORT std::string formatOptions(const RtabmapOptions& options);

}  // namespace engram
