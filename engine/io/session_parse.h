// Parsing and checking of session.json and ground_truth.json (spec v1), without
// touching any file they name. Every problem is recorded with its location
// ("session.json:/camera/K/0") and what was expected; parsing continues past problems
// so one pass reports them all.
#pragma once

#include <optional>
#include <string>

#include <nlohmann/json.hpp>

#include "engine/core/problems.h"
#include "engine/io/bundle_limits.h"
#include "engine/io/session.h"

namespace skinmap {

// Parses JSON text; on a syntax error records "LOCATION: line L, column C: ..." .
std::optional<nlohmann::json> parse_json_text(const std::string& text, const std::string& location,
                                              ProblemList& problems);

// Returns the session when session.json is structurally valid (problems may still hold
// entries for the optional parts that were dropped); nothing when a required part is
// unusable.
std::optional<Session> parse_session(const nlohmann::json& root, const BundleLimits& limits,
                                     ProblemList& problems);

// ground_truth.json for a session with `frame_count` frames.
std::optional<GroundTruth> parse_ground_truth(const nlohmann::json& root, std::size_t frame_count,
                                              ProblemList& problems);

// True for "YYYY-MM-DDTHH:MM:SS[.fff](Z|+hh:mm|-hh:mm)" with plausible field ranges.
bool is_iso8601_timestamp(const std::string& text);

// Tolerance for the rotation part of transforms written in JSON with finite precision.
inline constexpr double kJsonRigidTolerance = 1e-4;

}  // namespace skinmap
