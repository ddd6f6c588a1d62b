// Errors on the wire: RFC 9457 problem details (application/problem+json).
//
// Every error response carries type (a urn:fleetpick:problem:<slug> URI),
// title, status and detail. One naming a field adds where it was (pointer, a
// JSON pointer into the body; or parameter and in, for a query, path or
// header parameter), what was expected, and errors: every bad field found,
// in the same shape.
//
// Status per service error kind: bad_input 400, forbidden 403, not_found
// 404, conflict 409, unknown_sku and mismatch 422, internal 500,
// unavailable 503.
//
// Thread safety: pure functions.
#pragma once

#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "fleetpick/server/json_io.h"
#include "fleetpick/server/site_service.h"

namespace fleetpick::server {

inline constexpr std::string_view kProblemContentType = "application/problem+json";

struct Problem {
  int status = 500;
  std::string slug;  // the type is urn:fleetpick:problem:<slug>
  std::string title;
  std::string detail;
  std::vector<FieldError> errors;  // the first names pointer/parameter and expected
  std::vector<std::pair<std::string, std::string>> headers;  // e.g. WWW-Authenticate
};

int status_of(ErrorKind kind);

// A problem with the standard slug and title of `status` (400 ->
// "invalid-request", "Invalid request"; unknown statuses -> "error").
Problem problem(int status, std::string detail);
// 400 naming every bad field; detail is the first error's message.
Problem invalid_request(std::vector<FieldError> errors);
Problem problem_from(const ServiceError& error);

// The JSON body; instance is the request path.
std::string problem_body(const Problem& problem, std::string_view instance);

}  // namespace fleetpick::server
