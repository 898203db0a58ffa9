// `aumer`: the command-line entry point. Parses the subcommand and hands over to app/commands.
#include <CLI/CLI.hpp>
#include <cstdio>
#include <iostream>

#include "app/commands.h"

int main(int argc, char** argv) {
  using namespace aumer::app;
  CLI::App app{"aumer: vision-guided indoor mobile robot (ceiling-line localisation)"};
  app.set_help_all_flag("--help-all", "Show help for every subcommand");

  EstimateOptions estimate;
  auto* estimate_cmd =
      app.add_subcommand("estimate", "Vision pose estimate from single ceiling images (§6.5)");
  estimate_cmd->add_option("--config", estimate.config_path, "Configuration file (YAML)")->required();
  estimate_cmd->add_option("--method", estimate.method, "default | thesis (the ten steps of §6.5.1)");
  estimate_cmd->add_flag("--track", estimate.track, "Treat the images as consecutive video frames and track");
  estimate_cmd->add_option("images", estimate.images, "Images of the ceiling")->required();

  VpOptions vp;
  auto* vp_cmd = app.add_subcommand("vp", "Manhattan-world vanishing points and horizon of any scene (§8.2)");
  vp_cmd->add_option("--config", vp.config_path, "Configuration file (only camera: is read)")->required();
  vp_cmd->add_option("images", vp.images, "Images")->required();

  RenderOptions render;
  auto* render_cmd = app.add_subcommand("render", "Render synthetic ceiling images with their true poses");
  render_cmd->add_option("--config", render.config_path, "Configuration file (camera, mount, scene)");
  render_cmd->add_option("--out", render.out_dir, "Output directory")->required();
  render_cmd->add_option("--preset", render.preset, "clean | realistic | hard | corridor | distorted");
  render_cmd->add_option("--count", render.count, "Number of images")->check(CLI::Range(1, 100000));
  render_cmd->add_option("--seed", render.seed, "Random seed");

  std::string demo_out = "out/demo";
  auto* demo_cmd = app.add_subcommand("demo", "Estimate the bundled sample images and write overlays");
  demo_cmd->add_option("--out", demo_out, "Where to write the overlay images");

  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::string where = "aumer";
    for (const auto* sub : app.get_subcommands())
      where += " " + sub->get_name();
    std::fprintf(stderr, "%s: %s (see --help)\n", where.c_str(), e.what());
    return 2;
  }
  if (estimate_cmd->parsed()) return run_estimate(estimate);
  if (vp_cmd->parsed()) return run_vp(vp);
  if (render_cmd->parsed()) return run_render(render);
  return run_demo(demo_out);
}
