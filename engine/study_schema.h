// The study's keys, declared once: for every section (except the observer's,
// whose keys come from the observers) a table of its keys with the member
// each sets, its default, the values it accepts, its unit and a line of
// documentation. engine/study.cpp reads and validates the regular keys from
// these tables alone and records them in the resolved study; the irregular
// ones (cross-section checks, lists, SI conversions) it reads by hand, and
// they are listed here for the reference. `imrobust keys` prints the
// reference from the same tables (studies/README.md, "Keys").
#pragma once

#include <cmath>
#include <functional>
#include <limits>
#include <string>
#include <type_traits>
#include <vector>

#include <nlohmann/json.hpp>

#include "engine/study.h"

namespace imr::engine {

// A number as the study's messages and the reference write it (12 digits).
std::string format_number(double x);

// The names of an observer key's choices ("a|b|c", kernels/observer_concept.h), in order.
std::vector<std::string> choice_names(const ObserverKey& key);

// The values a number key accepts.
struct Range {
  static constexpr double kInf = std::numeric_limits<double>::infinity();
  double lo = -kInf, hi = kInf;
  bool lo_open = false, hi_open = false;
  bool contains(double x) const {
    return !std::isnan(x) && (lo_open ? x > lo : x >= lo) && (hi_open ? x < hi : x <= hi);
  }
  // "must be in [0, 1]", "must be > 0", ...: the error message's words.
  std::string describe() const;
  // "[0, 1]", "> 0", "any": the reference's.
  std::string text() const;
};
inline Range positive() { return {0, Range::kInf, true, false}; }
inline Range nonnegative() { return {0, Range::kInf, false, false}; }
inline Range between(double a, double b) { return {a, b, false, false}; }
inline Range any_finite() { return {-Range::kInf, Range::kInf, false, false}; }

namespace schema {

// How a key is written in a study, and so how a regular key is read.
enum class Type {
  number,   // a finite number in `range`
  integer,  // an integer in [lo, hi]
  boolean,
  text,     // any string
  choice,   // one of `choices`; the member holds its index
  other,    // lists, distributions, tables, a number or a name: read by hand
};

// One key of a section whose values live in a T (the Study, or one entry of
// an array of tables such as [[linear.tf]]).
template <class T>
struct Key {
  std::string name;  // under its section; dotted for a nested table ("base.frequency")
  Type type = Type::other;
  Range range = any_finite();        // number
  long long lo = 0, hi = 0;          // integer
  std::vector<std::string> choices;  // choice
  std::string unit, doc;
  // The value in T: a number, an integer, a boolean, a string, or a
  // choice's index. Unset: the key is stored nowhere in T, `value` is its default.
  std::function<nlohmann::json(const T&)> get;
  // Regular keys: the value read goes there (hand-read keys have none).
  std::function<void(T&, const nlohmann::json&)> set;
  // A default that depends on keys read before (it sets the member from
  // them, just before the key is read): `default_text` says it in words.
  std::function<void(T&)> prepare;
  nlohmann::json value;       // the default of a key with no member (get unset)
  std::string default_text;   // the reference's default, when it is not one value
  std::string range_text;     // the reference's accepted values, when the reader checks them by hand

  bool regular() const { return bool(set); }
  // The default: of the member in `defaults`, else `value`.
  nlohmann::json default_value(const T& defaults) const;
};

template <class T>
struct SectionSchema {
  std::string name;   // "linear.tf"
  std::string title;  // the reference's heading after `[name]`, e.g. " (outcome classes)"
  std::string intro;  // a paragraph before the table
  std::string note;   // a paragraph after it
  std::vector<Key<T>> keys;
  // The key of that name; std::logic_error if there is none (a reader's typo).
  const Key<T>& key(const std::string& name) const;
};

// The defaults every reader starts from: the Study's default member
// initializers, and the kernels' defaults for the drive (Table I's machine,
// the paper's control, the ideal inverter and sensors).
const Study& study_defaults();

// The sections whose keys live in the Study, in the order they are read and
// documented: study, machine, control, inverter, sensors, uncertainty,
// grid, mc, init, profile, run, thresholds, output, linear, linear.headline.
const std::vector<SectionSchema<Study>>& study_sections();
const SectionSchema<Study>& study_section(const std::string& name);
// The entries of [[linear.tf]], [[linear.mismatch]] and [[linear.sweep]].
const SectionSchema<LinearTfPoint>& linear_tf_section();
const SectionSchema<LinearMismatch>& linear_mismatch_section();
const SectionSchema<LinearSweep>& linear_sweep_section();
// [[sweep]]: read by hand (engine/study.cpp); its keys, for the reference.
struct ObserverSweepKeys {};
const SectionSchema<ObserverSweepKeys>& observer_sweep_section();

// The key reference: every section's heading and table, as markdown
// (studies/README.md holds it between its "keys" markers; `imrobust keys`).
std::string key_reference_markdown();

// ---- building keys -------------------------------------------------------------

// The member a path of pointers-to-member reaches: at<T, &T::a, &A::b>(t) is t.a.b.
template <class T, auto... M>
decltype(auto) at(T& t) {
  return (t .* ... .* M);
}

template <class T, auto... M>
using member_t = std::remove_cvref_t<decltype(at<T, M...>(std::declval<T&>()))>;

template <class T>
Key<T> key_of(std::string name, Type type, std::string unit, std::string doc) {
  Key<T> k;
  k.name = std::move(name);
  k.type = type;
  k.unit = std::move(unit);
  k.doc = std::move(doc);
  return k;
}

// A number key of a member.
template <class T, auto... M>
Key<T> number(std::string name, Range range, std::string unit, std::string doc) {
  Key<T> k = key_of<T>(std::move(name), Type::number, std::move(unit), std::move(doc));
  k.range = range;
  k.get = [](const T& t) { return nlohmann::json(double(at<const T, M...>(t))); };
  k.set = [](T& t, const nlohmann::json& v) { at<T, M...>(t) = member_t<T, M...>(v.get<double>()); };
  return k;
}

// An integer key of a member (of any arithmetic type).
template <class T, auto... M>
Key<T> integer(std::string name, long long lo, long long hi, std::string unit, std::string doc) {
  Key<T> k = key_of<T>(std::move(name), Type::integer, std::move(unit), std::move(doc));
  k.lo = lo, k.hi = hi;
  k.get = [](const T& t) { return nlohmann::json((long long)(at<const T, M...>(t))); };
  k.set = [](T& t, const nlohmann::json& v) { at<T, M...>(t) = member_t<T, M...>(v.get<long long>()); };
  return k;
}

template <class T, auto... M>
Key<T> boolean(std::string name, std::string doc) {
  Key<T> k = key_of<T>(std::move(name), Type::boolean, "", std::move(doc));
  k.get = [](const T& t) { return nlohmann::json(bool(at<const T, M...>(t))); };
  k.set = [](T& t, const nlohmann::json& v) { at<T, M...>(t) = v.get<bool>(); };
  return k;
}

template <class T, auto... M>
Key<T> text(std::string name, std::string doc) {
  Key<T> k = key_of<T>(std::move(name), Type::text, "", std::move(doc));
  k.get = [](const T& t) { return nlohmann::json(at<const T, M...>(t)); };
  k.set = [](T& t, const nlohmann::json& v) { at<T, M...>(t) = v.get<std::string>(); };
  return k;
}

// A choice whose member (an enum, or a bool) holds the index of the name.
template <class T, auto... M>
Key<T> choice(std::string name, std::vector<std::string> choices, std::string doc) {
  Key<T> k = key_of<T>(std::move(name), Type::choice, "", std::move(doc));
  k.choices = std::move(choices);
  k.get = [](const T& t) { return nlohmann::json(int(at<const T, M...>(t))); };
  k.set = [](T& t, const nlohmann::json& v) { at<T, M...>(t) = member_t<T, M...>(v.get<int>()); };
  return k;
}

// A key the reader reads by hand: listed with its default (`value`, or
// the member `get` shows) for the reference.
template <class T>
Key<T> listed(std::string name, Type type, nlohmann::json value, std::string unit, std::string doc) {
  Key<T> k = key_of<T>(std::move(name), type, std::move(unit), std::move(doc));
  k.value = std::move(value);
  return k;
}

template <class T>
nlohmann::json Key<T>::default_value(const T& defaults) const {
  return get ? get(defaults) : value;
}

template <class T>
const Key<T>& SectionSchema<T>::key(const std::string& n) const {
  for (const Key<T>& k : keys)
    if (k.name == n) return k;
  throw std::logic_error("no key '" + n + "' in the schema of [" + name + "]");
}

}  // namespace schema
}  // namespace imr::engine
