#include "apps/option_flags.h"
#include "core/overloaded.h"

#include <CLI/CLI.hpp>

namespace rivermetry {
OptionFlags::OptionFlags(CLI::App* sub, OptionTable& table) : table_(&table) {
  table.CheckUnique();
  for (OptionField& f : table.fields()) {
    const std::string name = "--" + f.flag;
    const std::string help = f.help + " [" + f.key + "]";
    CLI::Option* opt = std::visit(
        Overloaded{[&](bool* b) {
                     return f.flag_sets_false ? sub->add_flag("!" + name, *b, help)
                                              : sub->add_flag(name + ",!--no-" + f.flag, *b, help);
                   },
                   [&](OptionChoice& c) {
                     return sub
                         ->add_option_function<std::string>(
                             name, [set = c.set](const std::string& s) { set(s); }, help)
                         ->check(CLI::IsMember(c.names))
                         ->default_str(c.get());
                   },
                   [&](std::vector<double>* v) {
                     return sub->add_option(name, *v, help)->delimiter(',')->default_str(f.ValueString());
                   },
                   [&](std::vector<uint8_t>* v) {
                     return sub
                         ->add_option_function<std::string>(
                             name, [&f](const std::string& s) { f.SetFromString(s, "--" + f.flag); }, help)
                         ->default_str(f.ValueString());
                   },
                   [&](auto* p) { return sub->add_option(name, *p, help)->default_str(f.ValueString()); }},
        f.value);
    options_[f.key] = opt;
  }
}

bool OptionFlags::Given(const std::string& key) const {
  const auto it = options_.find(key);
  return it != options_.end() && it->second->count() > 0;
}

void OptionFlags::ApplyGiven(OptionTable& target) const {
  for (const OptionField& f : table_->fields())
    if (Given(f.key)) {
      OptionField* t = target.Find(f.key);
      if (t) t->SetFromJson(f.Get(), "--" + f.flag);
    }
}

std::vector<std::string> CommandLineOf(const OptionTable& table) {
  std::vector<std::string> args;
  for (const OptionField& f : table.fields()) {
    if (const auto* b = std::get_if<bool*>(&f.value)) {
      if (f.flag_sets_false) {
        if (!**b) args.push_back("--" + f.flag);
      } else {
        args.push_back(**b ? "--" + f.flag : "--no-" + f.flag);
      }
      continue;
    }
    if (std::holds_alternative<std::string*>(f.value)) {  // may be empty: "--flag=" would take the next word
      args.push_back("--" + f.flag);
      args.push_back(f.ValueString());
      continue;
    }
    args.push_back("--" + f.flag + "=" + f.ValueString());
  }
  return args;
}

}  // namespace rivermetry
