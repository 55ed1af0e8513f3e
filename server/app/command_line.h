// The command-line convention every rovdepth program follows, on CLI11:
//   --help / -h prints the usage line, what the program does and its flags, exit 0;
//   --version prints "NAME VERSION", exit 0;
//   a bad, incomplete, unknown or repeated flag, or a missing or extra positional argument,
//   prints one line naming the problem and the usage line on stderr, exit 2.
// Header-only (target rovdepth_command_line, CLI11 only), so that programs outside the
// composition root (the bench, rovdepth-camera-chain) follow it without linking rovdepth_app.

#pragma once

#include <charconv>
#include <cstddef>
#include <filesystem>
#include <iostream>
#include <optional>
#include <string>
#include <system_error>
#include <utility>
#include <vector>

#include <CLI/CLI.hpp>

namespace rovdepth::app {

// Exit status for a command line the program cannot run.
inline constexpr int kExitBadCommandLine = 2;

class CommandLine {
 public:
  // `synopsis`: the usage line after the program's name; `about`: what the program does
  // (printed by --help after the usage line); `footer`: printed by --help after the flags.
  CommandLine(std::string name, std::string synopsis, std::string about, std::string footer = "")
      : name_(std::move(name)), usage_("usage: " + name_ + " " + std::move(synopsis)) {
    app_.name(name_);
    app_.description(std::move(about));
    app_.footer(std::move(footer));
    app_.set_help_flag("-h,--help", "this text");
    app_.set_version_flag("--version", name_ + " " + ROVDEPTH_VERSION, "the version");
    auto formatter = std::make_shared<HelpFormatter>(usage_);
    formatter->column_width(24);
    app_.formatter(formatter);
  }

  CLI::App& app() { return app_; }

  // Parses argv. nullopt: the program should run; otherwise the exit status, after --help or
  // --version printed on stdout (0) or a refused command line on stderr (2).
  std::optional<int> Parse(int argc, char** argv) {
    // CLI11 2.1 refuses a repeated option but takes a repeated flag (--quick --quick) as given
    // once; either is more likely a mistake (an edited command line) than meant: refuse both.
    for (CLI::Option* option : app_.get_options()) {
      if (option != app_.get_help_ptr() && option != app_.get_version_ptr())
        option->multi_option_policy(CLI::MultiOptionPolicy::Throw);
    }
    try {
      app_.parse(argc, argv);
    } catch (const CLI::CallForHelp&) {
      std::cout << app_.help();
      return 0;
    } catch (const CLI::CallForVersion& version) {
      std::cout << version.what() << "\n";
      return 0;
    } catch (const CLI::ArgumentMismatch& error) {
      return Refuse(Plainly(error.what()));
    } catch (const CLI::ParseError& error) {
      return Refuse(error.what());
    }
    return std::nullopt;
  }

  // Refuses a command line the parser took but the program cannot use (e.g. flags that do not
  // go together), the way Parse refuses the others; returns the exit status.
  int Refuse(const std::string& why) const {
    std::cerr << name_ << ": " << why << "\n" << usage_ << "\n";
    return kExitBadCommandLine;
  }

 private:
  // CLI11's layout with our usage line first in place of its "Usage: NAME [OPTIONS]".
  class HelpFormatter : public CLI::Formatter {
   public:
    explicit HelpFormatter(std::string usage) : usage_(std::move(usage)) {}
    std::string make_help(const CLI::App* app, std::string name,
                          CLI::AppFormatMode mode) const override {
      if (mode == CLI::AppFormatMode::Sub) return CLI::Formatter::make_help(app, name, mode);
      std::string text = usage_ + "\n";
      if (!app->get_description().empty()) text += "\n" + app->get_description() + "\n";
      text += make_positionals(app) + make_groups(app, mode);
      if (!app->get_footer().empty()) text += "\n" + make_footer(app);
      return text;
    }

   private:
    std::string usage_;
  };

  // CLI11 2.1 words a flag without its value "--port: 1 required N missing" and a repeated one
  // "--port: At Most 1 required but received 2"; says those plainly, anything else as it is.
  std::string Plainly(const std::string& what) {
    const std::size_t colon = what.find(": ");
    const CLI::Option* option =
        colon == std::string::npos ? nullptr : app_.get_option_no_throw(what.substr(0, colon));
    if (option == nullptr) return what;
    const std::string flag = what.substr(0, colon);
    const auto ends_with = [&](const std::string& end) {
      return what.size() >= end.size() &&
             what.compare(what.size() - end.size(), end.size(), end) == 0;
    };
    if (ends_with(" missing")) return flag + " needs a value (" + option->get_type_name() + ")";
    const std::size_t received = what.rfind("received ");
    if (what.find("At Most 1 required") != std::string::npos && received != std::string::npos)
      return flag + " is given " + what.substr(received + 9) + " times; give it once";
    return what;
  }

  std::string name_, usage_;
  CLI::App app_;
};

// Validators whose messages name what was expected and the value given ("--port: expected an
// integer in 0 .. 65535, got '99999'"; CLI11 puts the flag in front). Their descriptions are
// empty so that the help shows each option's own type name (N, FILE) and states the range in
// its description.

inline CLI::Validator IntegerIn(int lo, int hi) {
  return CLI::Validator(
      [lo, hi](std::string& text) -> std::string {
        int value = 0;
        const char* end = text.data() + text.size();
        const auto [ptr, ec] = std::from_chars(text.data(), end, value);
        if (ec == std::errc() && ptr == end && value >= lo && value <= hi) return {};
        return "expected an integer in " + std::to_string(lo) + " .. " + std::to_string(hi) +
               ", got '" + text + "'";
      },
      "");
}

inline CLI::Validator OneOf(std::vector<std::string> names) {
  return CLI::Validator(
      [names = std::move(names)](std::string& text) -> std::string {
        std::string expected;
        for (std::size_t i = 0; i < names.size(); ++i) {
          if (text == names[i]) return {};
          expected += (i == 0 ? "" : i + 1 == names.size() ? " or " : ", ") + names[i];
        }
        return "expected " + expected + ", got '" + text + "'";
      },
      "");
}

// `what`: the kind of value expected, e.g. "a folder".
inline CLI::Validator NotEmpty(std::string what) {
  return CLI::Validator(
      [what = std::move(what)](std::string& text) -> std::string {
        return text.empty() ? "expected " + what + ", got an empty value" : std::string();
      },
      "");
}

// --config FILE of the programs that run a rig (the server, the evaluation): one wording and
// one default, the built-in synthetic dive (`path` holds it on entry).
inline CLI::Option* AddRigConfigOption(CLI::App& app, std::filesystem::path& path) {
  return app
      .add_option("--config", path,
                  "rig configuration (JSON, see shared/config.schema.json);\n"
                  "default: the built-in synthetic dive, config/synthetic-dive.json")
      ->type_name("FILE");
}

}  // namespace rovdepth::app
