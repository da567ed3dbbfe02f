#pragma once
// Private to the ase_client library (client/*.cpp; never included from
// elsewhere): the helpers its files share. Calls client.h only.

#include <map>
#include <string>

#include "client.h"

namespace ase::client_detail {

/// trace_point (client.h), under the name the client's files use.
inline void trace(const char* what) { trace_point(what); }

/// Identifiers longer than the IDL's bound would be cut by the generated types.
/// @throws std::invalid_argument naming `what`, its length and the bound.
void check_id_length(const char* what, const std::string& id);

/// Keeps the newest status under `key`; a terminal state is never overwritten
/// by an older (non-terminal) sample.
void keep_newest(std::map<std::string, ase_wire::JobStatus>& statuses, const std::string& key,
                 const ase_wire::JobStatus& s);

}  // namespace ase::client_detail
