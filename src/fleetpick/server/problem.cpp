#include "fleetpick/server/problem.h"

#include <fmt/format.h>

#include <nlohmann/json.hpp>

namespace fleetpick::server {

using nlohmann::json;

namespace {

struct StatusName {
  int status;
  std::string_view slug, title;
};

constexpr StatusName kStatusNames[] = {
    {400, "invalid-request", "Invalid request"},
    {401, "unauthorized", "Authentication required"},
    {403, "forbidden", "Forbidden"},
    {404, "not-found", "Not found"},
    {405, "method-not-allowed", "Method not allowed"},
    {409, "conflict", "Conflict"},
    {413, "payload-too-large", "Request body too large"},
    {415, "unsupported-media-type", "Unsupported media type"},
    {422, "unprocessable", "Unprocessable request"},
    {500, "internal", "Internal error"},
    {503, "unavailable", "Service unavailable"},
};

json where_json(const FieldError& error) {
  json out = json::object();
  if (error.in == ParamIn::kBody) {
    out["pointer"] = error.name;
  } else {
    out["parameter"] = error.name;
    out["in"] = to_string(error.in);
  }
  return out;
}

}  // namespace

int status_of(ErrorKind kind) {
  switch (kind) {
    case ErrorKind::kBadInput:
      return 400;
    case ErrorKind::kForbidden:
      return 403;
    case ErrorKind::kNotFound:
      return 404;
    case ErrorKind::kConflict:
      return 409;
    case ErrorKind::kUnknownSku:
    case ErrorKind::kMismatch:
      return 422;
    case ErrorKind::kUnavailable:
      return 503;
    case ErrorKind::kInternal:
      return 500;
  }
  return 500;
}

Problem problem(int status, std::string detail) {
  Problem p;
  p.status = status;
  p.slug = "error";
  p.title = "Error";
  for (const auto& name : kStatusNames) {
    if (name.status == status) {
      p.slug = name.slug;
      p.title = name.title;
    }
  }
  p.detail = std::move(detail);
  return p;
}

Problem invalid_request(std::vector<FieldError> errors) {
  std::string detail = errors.empty() ? std::string("invalid request") : errors.front().message;
  if (errors.size() > 1) detail += fmt::format(" (and {} more in errors)", errors.size() - 1);
  Problem p = problem(400, std::move(detail));
  p.errors = std::move(errors);
  return p;
}

Problem problem_from(const ServiceError& error) {
  Problem p = problem(status_of(error.kind), error.message);
  if (error.kind == ErrorKind::kUnknownSku) {
    p.slug = "unknown-sku";
    p.title = "Unknown SKU";
  } else if (error.kind == ErrorKind::kMismatch) {
    p.slug = "mismatch";
    p.title = "Scan does not match the task";
  }
  if (!error.field.empty() || !error.expected.empty()) {
    p.errors.push_back({ParamIn::kBody, error.field, error.message, error.expected});
  }
  for (const ServiceError::Also& also : error.also)
    p.errors.push_back({ParamIn::kBody, also.field, also.message, also.expected});
  if (!error.also.empty()) p.detail += fmt::format(" (and {} more in errors)", error.also.size());
  return p;
}

std::string problem_body(const Problem& problem, std::string_view instance) {
  json body = {{"type", "urn:fleetpick:problem:" + problem.slug},
               {"title", problem.title},
               {"status", problem.status},
               {"detail", problem.detail},
               {"instance", instance}};
  if (!problem.errors.empty()) {
    const FieldError& first = problem.errors.front();
    body.update(where_json(first));
    body["expected"] = first.expected;
    json errors = json::array();
    for (const auto& error : problem.errors) {
      json entry = where_json(error);
      entry["detail"] = error.message;
      entry["expected"] = error.expected;
      errors.push_back(std::move(entry));
    }
    body["errors"] = std::move(errors);
  }
  return dump_json(body);
}

}  // namespace fleetpick::server
