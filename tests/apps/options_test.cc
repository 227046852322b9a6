// One registration per option (core/options.h): every field of every stage goes through the CLI flags,
// the project file and options.json and comes back with the value it went in with; every flag is on the
// stage's real subcommand; the project file accepts every option the CLI accepts.
#include <filesystem>
#include <map>
#include <variant>

#include <CLI/CLI.hpp>
#include <gtest/gtest.h>

#include "apps/command.h"
#include "apps/option_flags.h"
#include "apps/project.h"
#include "apps/run_project.h"
#include "apps/stage_options.h"
#include "core/error.h"
#include "core/overloaded.h"
#include "discharge/discharge.h"
#include "core/file_util.h"
#include "tests/apps/example_project.h"
#include "tests/test_util.h"

namespace fs = std::filesystem;

namespace rivermetry {
namespace {

// A value other than the default that the stage still accepts (Check() passes: asserted through the
// project file below).
void Perturb(OptionField& f) {
  std::visit(Overloaded{[](bool* b) { *b = !*b; },
                        [](int* i) { *i = *i < 0 ? 3 : *i + 2; },  // +2 keeps odd window sizes odd; -1 = "all" 
                        [](int64_t* i) { *i += 2; },
                        [](uint64_t* i) { *i += 2; },
                        [&](double* d) {
                          if (!std::isfinite(*d)) *d = 1.5;     // unset (e.g. a known water level)
                          else if (*d == 0) *d = 0.25;
                          else *d *= 0.9;
                        },
                        [&](std::string* s) {
                          if (f.key == "camera_model" || f.key == "colmap.camera_model") *s = "SIMPLE_RADIAL";
                          else if (f.key == "crs") *s = "EPSG:25832";
                          else *s = *s + "_x";
                        },
                        [](std::vector<double>* v) { v->push_back(0.05); },
                        [](std::vector<uint8_t>* v) { v->push_back(7); },
                        [](OptionChoice& c) {
                          const std::string now = c.get();
                          for (size_t i = 0; i < c.names.size(); ++i)
                            if (c.names[i] == now) return c.set(c.names[(i + 1) % c.names.size()]);
                        }},
             f.value);
}

// Keys whose perturbed value would be an invalid combination or name a file: set by hand.
void MakeValid(const std::string& command, OptionTable& t) {
  auto set = [&](const std::string& key, const Json& v) {
    OptionField* f = t.Find(key);
    ASSERT_NE(f, nullptr) << command << ": " << key;
    f->SetFromJson(v, key);
  };
  if (command == "sfm") {
    set("input_model", "");  // a model folder that does not exist would be refused (and is an input)
    set("colmap.binary", "colmap");
    set("colmap.sift_first_octave", 0);  // -1 -> 3 would be outside -1..2
  }
  if (command == "ptv") {
    set("tracker.method", "lk");
    set("coregistration.detector", "orb");
  }
  if (command == "discharge") set("coefficient.roughness_z0_m", 0.001);
  if (command == "rating") {
    set("control_types", "section,channel,overbank");  // "_x" names no control type
    set("max_rhat", 1.1);                               // 0.9 x 1.05 would be below 1
  }
  if (command == "import") {
    set("crs", "EPSG:32633");  // a WGS84 UTM zone
    set("cloud_shift_m", Json::array({1.0, -2.0, 0.5}));
  }
  if (command == "calibrate") {
    set("pattern_cols", 9);  // an odd + even pattern for the deformable board model
    set("pattern_rows", 6);
  }
}

std::unique_ptr<BoundOptions> Perturbed(const StageOptionsSpec& spec) {
  auto b = spec.make();
  for (OptionField& f : b->table().fields()) Perturb(f);
  MakeValid(spec.command, b->table());
  return b;
}

TEST(Options, EveryStageRegistersUniqueKeysAndFlags) {
  for (const auto& spec : StageOptionsSpecs()) {
    auto b = spec.make();
    EXPECT_GT(b->table().fields().size(), 3u) << spec.command;
    EXPECT_NO_THROW(b->table().CheckUnique()) << spec.command;
    for (const OptionField& f : b->table().fields()) EXPECT_FALSE(f.help.empty()) << spec.command << " " << f.key;
  }
}

TEST(Options, EveryFieldRoundTripsThroughOptionsJson) {
  for (const auto& spec : StageOptionsSpecs()) {
    const auto defaults = spec.make();
    const auto a = Perturbed(spec);
    // The perturbation changed every field but the few set by hand, so the comparison below means something.
    int changed = 0;
    for (size_t i = 0; i < a->table().fields().size(); ++i)
      changed += a->table().fields()[i].Get() != defaults->table().fields()[i].Get();
    EXPECT_GE(changed, static_cast<int>(a->table().fields().size()) - 4) << spec.command;
    // Through a file, as a stage writes options.json and a user or the Python module reads it back.
    const std::string file = testing::TempDir("options_json") + "/" + spec.command + ".json";
    WriteEffectiveOptions(fs::path(file).parent_path().string(), spec.command, a->table().ToJson());
    fs::rename(fs::path(file).parent_path() / "options.json", file);
    auto b = spec.make();
    b->table().ReadJson(LoadJsonFile(file).at("options"), file);
    EXPECT_EQ(b->table().ToJson(), a->table().ToJson()) << spec.command;
  }
}

TEST(Options, EveryFieldRoundTripsThroughItsCliFlag) {
  for (const auto& spec : StageOptionsSpecs()) {
    const auto a = Perturbed(spec);
    auto b = spec.make();
    CLI::App app;
    OptionFlags flags(&app, b->table());
    std::vector<std::string> args = CommandLineOf(a->table());
    std::reverse(args.begin(), args.end());  // CLI11 takes the arguments last first
    ASSERT_NO_THROW(app.parse(args)) << spec.command;
    EXPECT_EQ(b->table().ToJson(), a->table().ToJson()) << spec.command;
    for (const OptionField& f : b->table().fields())
      if (f.Get() != spec.make()->table().Find(f.key)->Get()) {
        EXPECT_TRUE(flags.Given(f.key)) << f.key;
      }
  }
}

TEST(Options, EveryFlagIsOnTheStagesSubcommandWithItsDefaultShown) {
  for (const auto& spec : StageOptionsSpecs()) {
    const CommandSpec* cmd = nullptr;
    for (const auto& c : RegisteredCommands())
      if (c.name == spec.command) cmd = &c;
    ASSERT_NE(cmd, nullptr) << spec.command;
    CLI::App app;
    CLI::App* sub = app.add_subcommand(cmd->name, cmd->description);
    ASSERT_NO_THROW(cmd->setup(sub)) << spec.command;  // also: no flag of the table clashes with an input flag
    auto b = spec.make();
    for (const OptionField& f : b->table().fields()) {
      const CLI::Option* o = sub->get_option_no_throw("--" + f.flag);
      ASSERT_NE(o, nullptr) << spec.command << ": --" << f.flag << " (" << f.key << ")";
      if (!std::holds_alternative<bool*>(f.value)) {
        EXPECT_EQ(o->get_default_str(), f.ValueString()) << spec.command << ": --" << f.flag;
      }
    }
    if (spec.command == "ptv") {
      EXPECT_NE(sub->help().find("[tracker.template_size_px]"), std::string::npos);
    }
  }
}

// JSON -> YAML with numbers written as their shortest round-trip text.
YAML::Node ToYaml(const Json& j) {
  if (j.is_object()) {
    YAML::Node n(YAML::NodeType::Map);
    for (const auto& [k, v] : j.items()) n[k] = ToYaml(v);
    return n;
  }
  if (j.is_array()) {
    YAML::Node n(YAML::NodeType::Sequence);
    for (const auto& v : j) n.push_back(ToYaml(v));
    return n;
  }
  if (j.is_string()) return YAML::Node(j.get<std::string>());
  if (j.is_number_float()) return YAML::Node(fmt::format("{}", j.get<double>()));
  return YAML::Node(j.dump());
}

const YAML::Node& BlockOf(const Project& p, const std::string& block) {
  static const std::map<std::string, YAML::Node Project::*> members = {
      {"sfm", &Project::sfm},         {"water_level", &Project::water_level}, {"refraction", &Project::refraction},
      {"surface", &Project::surface}, {"sections", &Project::sections_options}, {"ptv", &Project::ptv},
      {"lspiv", &Project::lspiv},     {"stiv", &Project::stiv},               {"discharge", &Project::discharge},
      {"ortho", &Project::ortho},     {"import", &Project::import_options}};
  return p.*members.at(block);
}

TEST(Options, TheProjectFileAcceptsEveryOptionOfEveryStageAndReadsItBack) {
  const std::string dir = testing::ExampleProject("options_project");
  YAML::Node root = LoadYamlFile(dir + "/project.yaml");
  std::map<std::string, Json> sent;
  for (const auto& spec : StageOptionsSpecs()) {
    if (spec.project_block.empty()) continue;
    const auto a = Perturbed(spec);
    sent[spec.project_block] = a->table().ToJson();
    root[spec.project_block] = ToYaml(sent[spec.project_block]);
  }
  YAML::Emitter out;
  out << root;
  WriteFileAtomic(dir + "/project.yaml", std::string(out.c_str()) + "\n");
  const Project p = ReadProject(dir + "/project.yaml");
  // `rivermetry run` reads each block with the stage's registration and checks the values.
  EXPECT_NO_THROW(ValidateProjectOptions(p));
  for (const auto& spec : StageOptionsSpecs()) {
    if (spec.project_block.empty()) continue;
    auto b = spec.make();
    b->table().ReadYaml(BlockOf(p, spec.project_block), p.file, spec.project_block);
    EXPECT_EQ(b->table().ToJson(), sent[spec.project_block]) << spec.project_block;
  }
}

TEST(Options, BadValuesAreInputErrorsNamingTheFileLineAndKey) {
  const std::string dir = testing::TempDir("options_bad");
  auto b = std::make_unique<BoundOptionsOf<discharge::DischargeOptions>>();
  auto error = [&](const std::string& yaml) -> std::string {
    WriteFileAtomic(dir + "/p.yaml", yaml);
    try {
      b->table().ReadYaml(LoadYamlFile(dir + "/p.yaml")["discharge"], dir + "/p.yaml", "discharge");
    } catch (const InputError& e) {
      return e.what();
    }
    return "";
  };
  EXPECT_NE(error("discharge:\n  station_count: many\n").find("p.yaml:2: key 'discharge.station_count' has the wrong "
                                                               "type (value 'many', expected an integer)"),
            std::string::npos);
  EXPECT_NE(error("discharge:\n  coefficient:\n    modle: log\n").find("p.yaml:3: unknown key 'discharge.coefficient.modle' "
                                                                        "(known: model, constant"),
            std::string::npos);
  EXPECT_NE(error("discharge:\n  fill: spline\n").find("key 'discharge.fill': 'spline' is not one of depth-law, "
                                                       "interpolate, zero"),
            std::string::npos);
  EXPECT_NE(error("discharge:\n  coefficient: 0.8\n").find("'discharge.coefficient' must be a mapping"),
            std::string::npos);
  EXPECT_EQ(error("discharge:\n  coefficient:\n    model: log\n"), "");
  EXPECT_EQ(b->value.coefficient.model, discharge::CoefficientModel::kLogLaw);
  // JSON: the same checks.
  EXPECT_THROW(b->table().ReadJson(Json{{"seed", -3}}, "options.json"), InputError);
  EXPECT_THROW(b->table().ReadJson(Json{{"stations", 3}}, "options.json"), InputError);
  EXPECT_THROW(b->table().ReadJson(Json{{"fill", "spline"}}, "options.json"), InputError);
  // CLI: a value outside the choices is refused by the parser.
  CLI::App app;
  OptionFlags flags(&app, b->table());
  std::vector<std::string> args = {"spline", "--fill"};
  EXPECT_THROW(app.parse(args), CLI::ValidationError);
}

TEST(Options, ConfigFileValuesAreOverriddenByTheFlagsGivenOnly) {
  const std::string dir = testing::TempDir("options_config");
  WriteFileAtomic(dir + "/c.yaml", "discharge:\n  station_count: 31\n  seed: 9\n");
  discharge::DischargeOptions cli;
  OptionTable t;
  discharge::DescribeOptions(t.Root(), cli);
  CLI::App app;
  OptionFlags flags(&app, t);
  std::vector<std::string> args = {"5", "--seed"};
  app.parse(args);
  const discharge::DischargeOptions o = WithConfigFile(cli, flags, dir + "/c.yaml", "discharge");
  EXPECT_EQ(o.station_count, 31);  // from the file
  EXPECT_EQ(o.seed, 5u);           // the flag wins
  EXPECT_EQ(o.monte_carlo_draws, discharge::DischargeOptions{}.monte_carlo_draws);  // default
}

}  // namespace
}  // namespace rivermetry
