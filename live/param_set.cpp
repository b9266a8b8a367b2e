// ParamSet: declarations, parsing of "NAME=VALUE", the posted-change queue.
#include "live/param_set.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <sstream>
#include <stdexcept>

#include "live/echo.hpp"

namespace cubism::live {

namespace {

std::string trim(std::string_view text) {
  std::size_t a = 0, b = text.size();
  while (a < b && (text[a] == ' ' || text[a] == '\t')) ++a;
  while (b > a && (text[b - 1] == ' ' || text[b - 1] == '\t')) --b;
  return std::string(text.substr(a, b - a));
}

std::optional<double> parse_number(std::string_view text) {
  double value = 0.0;
  const char* end = text.data() + text.size();
  auto [ptr, ec] = std::from_chars(text.data(), end, value);
  if (ec != std::errc() || ptr != end || !std::isfinite(value)) return std::nullopt;
  return value;
}

std::string number_text(double value) {
  std::ostringstream out;
  out << value;
  return out.str();
}

}  // namespace

ParamId ParamSet::add(ParamSpec spec) {
  spec.name = prefix_ + spec.name;
  if (find(spec.name)) throw std::logic_error("parameter declared twice: " + spec.name);
  spec.usable_min = spec.min;
  spec.usable_max = spec.max;
  specs_.push_back(std::move(spec));
  values_.push_back(specs_.back().default_value);
  asked_.push_back(specs_.back().default_value);
  return static_cast<ParamId>(specs_.size() - 1);
}

ParamId ParamSet::add_real(std::string name, double min, double max, double default_value, std::string unit,
                           std::string description, ReadAt read_at, Curve curve) {
  ParamSpec spec;
  spec.name = std::move(name);
  spec.type = ParamType::real;
  spec.min = min;
  spec.max = max;
  spec.default_value = default_value;
  spec.unit = std::move(unit);
  spec.description = std::move(description);
  spec.read_at = read_at;
  spec.curve = curve;
  return add(std::move(spec));
}

ParamId ParamSet::add_real_with_variance(std::string name, double min, double max, double default_value,
                                         double variance_max, double variance_default, std::string unit, std::string description,
                                         ReadAt read_at) {
  const std::string var_name = name + ".var";
  const std::string var_description = "spread of the per-element random perturbation of " + name + " (+/-)";
  const ParamId mean = add_real(std::move(name), min, max, default_value, unit, std::move(description), read_at);
  const ParamId var = add_real(var_name, 0.0, variance_max, variance_default, std::move(unit), var_description, read_at);
  specs_[static_cast<std::size_t>(mean)].variance = var;
  specs_[static_cast<std::size_t>(var)].variance_of = mean;
  return mean;
}

ParamId ParamSet::add_integer(std::string name, int min, int max, int default_value, std::string description,
                              ReadAt read_at) {
  ParamSpec spec;
  spec.name = std::move(name);
  spec.type = ParamType::integer;
  spec.min = min;
  spec.max = max;
  spec.default_value = default_value;
  spec.description = std::move(description);
  spec.read_at = read_at;
  return add(std::move(spec));
}

ParamId ParamSet::add_seed(std::string name, std::string description, ReadAt read_at) {
  const ParamId id = add_integer(std::move(name), 0, kSeedMax, 0, std::move(description), read_at);
  specs_[static_cast<std::size_t>(id)].stepped = true;
  return id;
}

ParamId ParamSet::add_boolean(std::string name, bool default_value, std::string description, ReadAt read_at) {
  ParamSpec spec;
  spec.name = std::move(name);
  spec.type = ParamType::boolean;
  spec.min = 0;
  spec.max = 1;
  spec.default_value = default_value ? 1.0 : 0.0;
  spec.description = std::move(description);
  spec.read_at = read_at;
  return add(std::move(spec));
}

ParamId ParamSet::add_choice(std::string name, std::vector<std::string> choices, int default_index,
                             std::string description, ReadAt read_at) {
  ParamSpec spec;
  spec.name = std::move(name);
  spec.type = ParamType::choice;
  spec.min = 0;
  spec.max = static_cast<double>(choices.size()) - 1;
  spec.default_value = default_index;
  spec.choices = std::move(choices);
  spec.description = std::move(description);
  spec.read_at = read_at;
  return add(std::move(spec));
}

std::optional<ParamId> ParamSet::find(std::string_view name) const {
  for (std::size_t i = 0; i < specs_.size(); ++i)
    if (specs_[i].name == name) return static_cast<ParamId>(i);
  return std::nullopt;
}

std::string ParamSet::check(ParamId id, double value) const {
  const ParamSpec& spec = specs_[static_cast<std::size_t>(id)];
  if (!std::isfinite(value)) return "parameter " + spec.name + ": value is not a finite number";
  if (value < spec.min || value > spec.max)
    return "parameter " + spec.name + ": " + number_text(value) + " is out of range [" + number_text(spec.min) +
           ", " + number_text(spec.max) + "]";
  if ((spec.type == ParamType::integer || spec.type == ParamType::choice) && value != std::floor(value))
    return "parameter " + spec.name + ": " + number_text(value) + " is not a whole number";
  return {};
}

std::string ParamSet::set(ParamId id, double value) {
  if (std::string error = check(id, value); !error.empty()) return error;
  set_asked(id, value);
  return {};
}

void ParamSet::set_asked(ParamId id, double value) {
  if (id < 0 || static_cast<std::size_t>(id) >= specs_.size()) return;
  const ParamSpec& spec = specs_[static_cast<std::size_t>(id)];
  values_[static_cast<std::size_t>(id)] = clamp_to_range(spec, value);
  asked_[static_cast<std::size_t>(id)] =
      std::isfinite(value) ? std::clamp(value, spec.min, spec.max) : values_[static_cast<std::size_t>(id)];
}

std::string ParamSet::set_text(std::string_view assignment) {
  ParamId id = -1;
  double value = 0.0;
  if (std::string error = parse_text(assignment, id, value); !error.empty()) return error;
  set_asked(id, value);
  return {};
}

std::string ParamSet::parse_text(std::string_view assignment, ParamId& id_out, double& value_out) const {
  const std::size_t eq = assignment.find('=');
  if (eq == std::string_view::npos)
    return "expected NAME=VALUE, got " + quoted(assignment);
  return parse_value(trim(assignment.substr(0, eq)), trim(assignment.substr(eq + 1)), id_out, value_out);
}

std::string ParamSet::parse_value(const std::string& name, const std::string& text, ParamId& id_out,
                                  double& value_out) const {
  const std::optional<ParamId> id = find(name);
  if (!id) return "unknown parameter " + quoted(name) + " (cubism styles lists them)";
  const ParamSpec& spec = specs_[static_cast<std::size_t>(*id)];
  auto accept = [&](double value) {
    std::string error = check(*id, value);
    if (error.empty()) {
      id_out = *id;
      value_out = value;
    }
    return error;
  };
  switch (spec.type) {
    case ParamType::boolean: {
      if (text == "true" || text == "on" || text == "1" || text == "yes") return accept(1.0);
      if (text == "false" || text == "off" || text == "0" || text == "no") return accept(0.0);
      return "parameter " + name + ": " + quoted(text) + " is not true or false";
    }
    case ParamType::choice: {
      for (std::size_t i = 0; i < spec.choices.size(); ++i)
        if (spec.choices[i] == text) return accept(static_cast<double>(i));
      std::string known;
      for (const std::string& c : spec.choices) known += (known.empty() ? "" : ", ") + c;
      return "parameter " + name + ": unknown choice " + quoted(text) + " (one of: " + known + ")";
    }
    case ParamType::integer:
    case ParamType::real: {
      const std::optional<double> value = parse_number(text);
      if (!value) return "parameter " + name + ": " + quoted(text) + " is not a number";
      return accept(*value);
    }
  }
  return "parameter " + name + ": unsupported type";
}

std::string ParamSet::format(ParamId id, double value) const {
  const ParamSpec& spec = specs_[static_cast<std::size_t>(id)];
  switch (spec.type) {
    case ParamType::boolean:
      return value != 0.0 ? "true" : "false";
    case ParamType::choice: {
      const auto index = static_cast<std::size_t>(std::clamp(value, spec.min, spec.max));
      return spec.choices[index];
    }
    case ParamType::integer:
    case ParamType::real:
      return number_text(value);
  }
  return number_text(value);
}

double ParamSet::clamp_to_range(const ParamSpec& spec, double value) const {
  if (!std::isfinite(value)) value = spec.default_value;
  value = std::clamp(value, spec.usable_min, spec.usable_max);
  if (spec.type != ParamType::real) {
    value = std::round(value);
    // An integer usable range with fractional ends: the whole numbers inside it.
    if (value < spec.usable_min) value = std::ceil(spec.usable_min);
    if (value > spec.usable_max) value = std::floor(spec.usable_max);
  }
  return value;
}

namespace {

// 0..1 onto [lo, hi] through the curve (exponential: equal steps multiply, where lo > 0).
double unit_to_value(const ParamSpec& s, double lo, double hi, double unit) {
  unit = std::isfinite(unit) ? std::clamp(unit, 0.0, 1.0) : 0.0;
  if (s.curve == Curve::exponential && lo > 0.0) return lo * std::pow(hi / lo, unit);
  return lo + unit * (hi - lo);
}

double value_to_unit(const ParamSpec& s, double lo, double hi, double value) {
  if (!(hi > lo)) return 0.0;
  value = std::isfinite(value) ? std::clamp(value, lo, hi) : lo;
  if (s.curve == Curve::exponential && lo > 0.0) return std::log(value / lo) / std::log(hi / lo);
  return (value - lo) / (hi - lo);
}

}  // namespace

double ParamSet::from_unit(ParamId id, double unit) const {
  const ParamSpec& s = spec(id);
  return clamp_to_range(s, unit_to_value(s, s.min, s.max, unit));
}

double ParamSet::to_unit(ParamId id, double value) const {
  const ParamSpec& s = spec(id);
  return value_to_unit(s, s.min, s.max, value);
}

double ParamSet::from_control(ParamId id, double unit) const {
  const ParamSpec& s = spec(id);
  return clamp_to_range(s, unit_to_value(s, s.usable_min, s.usable_max, unit));
}

double ParamSet::to_control(ParamId id, double value) const {
  const ParamSpec& s = spec(id);
  return value_to_unit(s, s.usable_min, s.usable_max, value);
}

void ParamSet::set_usable_range(ParamId id, double lo, double hi) {
  if (id < 0 || static_cast<std::size_t>(id) >= specs_.size()) return;
  ParamSpec& s = specs_[static_cast<std::size_t>(id)];
  if (!(lo <= hi)) {  // NaN or crossed: the whole range
    lo = s.min;
    hi = s.max;
  }
  s.usable_min = std::clamp(lo, s.min, s.max);
  s.usable_max = std::clamp(hi, s.min, s.max);
  // From what was asked: a value held by a narrower range comes back where the range gives it room.
  const auto i = static_cast<std::size_t>(id);
  values_[i] = clamp_to_range(s, asked_[i]);
  // A default is what the range gives it: only a value asked for (--set, a preset) stays asked beyond it.
  if (asked_[i] == s.default_value) asked_[i] = values_[i];
}

void ParamSet::post(ParamId id, double value) {
  if (id < 0 || static_cast<std::size_t>(id) >= specs_.size()) return;
  const double clamped = clamp_to_range(specs_[static_cast<std::size_t>(id)], value);
  std::lock_guard lock(posted_mutex_);
  posted_.push_back({id, clamped});
}

std::size_t ParamSet::apply_posted() {
  {
    std::lock_guard lock(posted_mutex_);
    posted_.swap(applying_);
  }
  for (const Posted& change : applying_) asked_[static_cast<std::size_t>(change.id)] = values_[static_cast<std::size_t>(change.id)] = change.value;
  const std::size_t applied = applying_.size();
  applying_.clear();
  return applied;
}

void ParamSet::snapshot(ParamSnapshot& out) const { out.values_.assign(values_.begin(), values_.end()); }

}  // namespace cubism::live
