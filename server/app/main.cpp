// rovdepth: the server. Composition root: builds the modules from the config, starts the named
// threads (capture, match, depth in the pipeline; the joint source's; the lws service loop in
// main's thread; a signal thread), and tears them down in reverse order.

#include <pthread.h>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <iostream>
#include <optional>
#include <string>
#include <thread>

#include <opencv2/core/utility.hpp>

#include "app/calibration_service.h"
#include "app/command_line.h"
#include "app/composition.h"
#include "app/control_service.h"
#include "app/layout_store.h"
#include "app/pipeline_backend.h"
#include "app/recorder.h"
#include "base/log.h"
#include "config/rovdepth_config.h"
#include "net/access.h"
#include "net/http_server.h"

namespace {

struct Arguments {
  std::filesystem::path config =
      std::filesystem::path(ROVDEPTH_SOURCE_DIR) / "config/synthetic-dive.json";
  std::optional<int> port;
  std::optional<std::string> bind;
  std::filesystem::path web_root = std::filesystem::path(ROVDEPTH_SOURCE_DIR) / "web";
  std::filesystem::path state_directory;  // empty: the config's, else the XDG default
  rovdepth::log::Level log_level = rovdepth::log::Level::kInfo;
};

// Parses the command line into `args`; nullopt: serve, otherwise the exit status (--help,
// --version, or a refused command line, which must never fall through to serving).
std::optional<int> ParseArguments(int argc, char** argv, Arguments& args) {
  rovdepth::app::CommandLine command_line(
      "rovdepth",
      "[--config FILE] [--port N] [--bind ADDR] [--web-root DIR] [--state-dir DIR] "
      "[--log-level LEVEL]",
      "Serves the distance overlay of a stereo camera and a robot arm to browsers.",
      "When ready it prints one line with its URL, http://HOST:PORT/. Ctrl-C or SIGTERM stops "
      "it.\nExit status: 0 stopped cleanly; 1 cannot listen; 2 bad command line, or a config\n"
      "that cannot be loaded or built.");
  CLI::App& app = command_line.app();
  rovdepth::app::AddRigConfigOption(app, args.config);
  int port = 0;
  CLI::Option* port_option =
      app.add_option("--port", port,
                     "TCP port, 0 .. 65535, 0 = any free port\n(default: the config's server.port)")
          ->type_name("N")
          ->check(rovdepth::app::IntegerIn(0, 65535));
  std::string bind;
  CLI::Option* bind_option =
      app.add_option("--bind", bind, "address to listen on (default: the config's server.bind)")
          ->type_name("ADDR")
          ->check(rovdepth::app::NotEmpty("an address"));
  app.add_option("--web-root", args.web_root,
                 "folder of the page (default: the source tree's web/)")
      ->type_name("DIR");
  app.add_option("--state-dir", args.state_directory,
                 "folder of the parameter changes, presets and history (default: the config's\n"
                 "state.directory, else $XDG_STATE_HOME/rovdepth/NAME or\n"
                 "~/.local/state/rovdepth/NAME)")
      ->type_name("DIR")
      ->check(rovdepth::app::NotEmpty("a folder"));
  std::string log_level = "info";
  app.add_option("--log-level", log_level,
                 "debug, info, warning or error: the log on stderr shows this level and above\n"
                 "(default: info)")
      ->type_name("LEVEL")
      ->check(rovdepth::app::OneOf({"debug", "info", "warning", "error"}));
  if (auto exit_code = command_line.Parse(argc, argv)) return exit_code;
  rovdepth::log::ParseLevel(log_level, args.log_level);  // the validator admitted only names
  if (port_option->count() > 0) args.port = port;
  if (bind_option->count() > 0) args.bind = bind;
  return std::nullopt;
}

}  // namespace

int main(int argc, char** argv) {
  using namespace rovdepth;
  Arguments args;
  if (auto exit_code = ParseArguments(argc, argv, args)) return *exit_code;
  log::SetLevel(args.log_level);

  // Signals go to one thread that turns them into a clean stop; block them everywhere else.
  sigset_t stop_signals;
  sigemptyset(&stop_signals);
  sigaddset(&stop_signals, SIGINT);
  sigaddset(&stop_signals, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &stop_signals, nullptr);
  std::signal(SIGPIPE, SIG_IGN);  // a browser closing mid-frame is not an error

  config::LoadResult loaded = config::LoadConfig(args.config);
  if (!loaded.ok()) {
    log::Error("rovdepth", loaded.error);
    return 2;
  }
  config::RovdepthConfig file_config = *loaded.config;
  config::ResolveStatePaths(file_config, args.state_directory,
                            config::StateEnvironment::FromProcess());
  log::Info("rovdepth", "version ", ROVDEPTH_VERSION, ", config ", file_config.file.string(), " (",
            file_config.name, ")");
  for (const std::string& note : file_config.notes) log::Info("config", "note: ", note);

  // The live parameters: the config's values with the changes saved in the state directory
  // (logged there); the rig is built from them and every accepted change is applied to it.
  std::unique_ptr<app::Rig> rig;
  app::ControlService control(file_config, [&rig](const config::RovdepthConfig& next) {
    return rig ? rig->Apply(next) : uint64_t{0};
  });
  const config::RovdepthConfig config = control.current();
  log::Info("config", "effective configuration: ", config::ToJson(config).dump());
  log::Info("config", "state directory ", control.state_directory().string());

  // The pipeline's parallelism is its stage threads and each matcher's own pool. OpenCV's pool
  // on top (remap, colour conversion, JPEG) would only compete with the matcher for the cores,
  // and its idle workers spin before they sleep.
  cv::setNumThreads(1);

  std::string error;
  rig = app::BuildRig(config, error);
  if (!rig) {
    log::Error("rovdepth", error);
    return 2;
  }
  app::PipelineBackend backend(*rig->pipeline);
  // Every accepted change reaches every dashboard at once, on /ws/v1/telemetry.
  control.SetChangeListener(
      [&backend](const nlohmann::json& event) { backend.PublishTelemetryEvent(event); });

  net::ServerOptions server_options;
  server_options.bind_address = args.bind.value_or(config.server.bind);
  server_options.port = args.port.value_or(config.server.port);
  server_options.web_root = args.web_root;
  server_options.shared_root = std::filesystem::path(ROVDEPTH_SOURCE_DIR) / "shared";
  net::LoadedTokens tokens = net::LoadOrCreateTokens(
      config.access.pilot_token_file, config.access.observer_token_file, net::ProcessEnvironment());
  if (!tokens.access) {
    log::Error("rovdepth", tokens.error);
    return 2;
  }
  server_options.access = *tokens.access;
  server_options.access.open_reads = config.access.open_reads == config::OpenReads::kAlways ||
                                     (config.access.open_reads == config::OpenReads::kLoopback &&
                                      net::IsLoopbackAddress(server_options.bind_address));
  log::Info("access", "reads ",
            server_options.access.open_reads ? "open to anyone" : "need a token",
            " (access.open_reads ", config::Name(config.access.open_reads), ", bound to ",
            server_options.bind_address, ")");
  if (auto why = server_options.Check()) {
    log::Error("rovdepth", *why);
    return 2;
  }
  // The dashboard layouts the pilot saves, beside the parameters (layouts.json).
  app::LayoutStore layouts(control.state_directory());
  // Recordings of the dive (POST /api/v1/recording), beside the state.
  app::Recorder recorder(control.state_directory() / "recordings", *rig->pipeline,
                         *rig->joint_source,
                         [&rig] { return config::ToJson(rig->running_config()); });
  // Calibration from the dashboard (/api/v1/calibration*): views in the state directory, the
  // result applied to the running rig and saved to the config file.
  app::CalibrationServiceOptions calibration_options;
  calibration_options.folder = control.state_directory() / "calibration";
  calibration_options.config_file = file_config.file;
  app::CalibrationService calibration(calibration_options, *rig->pipeline,
                                      [&rig, &control](const camera::StereoRig& calibrated) {
                                        auto applied = rig->ApplyCalibration(calibrated);
                                        if (std::holds_alternative<uint64_t>(applied))
                                          control.AdoptCalibration(calibrated);
                                        return applied;
                                      });
  net::HttpServer server(server_options, backend, &control, &layouts, &recorder, &calibration);
  if (auto why = server.Start()) {
    log::Error("rovdepth", *why);
    return 1;
  }

  std::thread signal_thread([&] {
    int signal_number = 0;
    sigwait(&stop_signals, &signal_number);
    log::Info("rovdepth", strsignal(signal_number), ", stopping");
    server.RequestStop();
  });

  rig->Start();
  const std::string host =
      server_options.bind_address == "0.0.0.0" || server_options.bind_address.empty()
          ? "127.0.0.1"
          : server_options.bind_address;
  std::cout << "rovdepth: serving " << config.name << " at http://" << host << ":" << server.port()
            << "/" << std::endl;
  // Whoever opens that URL must know how to get in (the tokens themselves are never printed).
  if (!std::getenv("ROVDEPTH_PILOT_TOKEN") && !config.access.pilot_token_file.empty())
    std::cout << "rovdepth: the pilot signs in with the token in "
              << config.access.pilot_token_file.string() << std::endl;
  if (!server_options.access.open_reads && !std::getenv("ROVDEPTH_OBSERVER_TOKEN") &&
      !config.access.observer_token_file.empty())
    std::cout << "rovdepth: observers sign in with the token in "
              << config.access.observer_token_file.string() << std::endl;

  server.Run();
  rig->Stop();
  // Release the signal thread if the loop ended for another reason.
  pthread_kill(signal_thread.native_handle(), SIGTERM);
  signal_thread.join();
  log::Info("rovdepth", "stopped");
  return 0;
}
