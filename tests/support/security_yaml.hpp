// Test support: the `network.security` block of a secured trial, credentials from
// scripts/security in creds/ (relative to the trial file), `{node}` substituted per node.
#pragma once

namespace csc::test {

/// To be appended under `network:` (two-space indentation).
inline constexpr const char* kSecurityBlock =
    "  security:\n"
    "    identity_ca: creds/ca.pem\n"
    "    permissions_ca: creds/ca.pem\n"
    "    governance: creds/governance.p7s\n"
    "    certificate: \"creds/{node}.pem\"\n"
    "    private_key: \"creds/{node}.key\"\n"
    "    permissions: \"creds/{node}.permissions.p7s\"\n";

}  // namespace csc::test
