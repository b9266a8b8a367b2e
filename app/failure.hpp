// What went wrong, as a value: its kind, from which the exit status comes,
// and one line for the person who reads it. Nothing chooses a status from
// the text of a message.
#pragma once

#include <string>
#include <utility>

namespace cubism::app {

enum class FailureKind {
  none,
  bad_input,  // what the run was given cannot be had (a file, a value, a device or size at start): status 2
  failed,     // something broke while running: status 1
};

struct Failure {
  FailureKind kind = FailureKind::none;
  std::string message;  // one line; empty for none

  static Failure bad_input(std::string message) { return {FailureKind::bad_input, std::move(message)}; }
  static Failure failed(std::string message) { return {FailureKind::failed, std::move(message)}; }
  // `message` empty: none; else a failure of `kind`.
  static Failure of(FailureKind kind, std::string message) {
    return message.empty() ? Failure{} : Failure{kind, std::move(message)};
  }

  explicit operator bool() const { return kind != FailureKind::none; }
  int exit_status() const { return kind == FailureKind::bad_input ? 2 : kind == FailureKind::failed ? 1 : 0; }
};

}  // namespace cubism::app
