// Editing a record as JSON in tests: the checksum made anew, and the check
// that the reader refuses the edit with a message naming what is wrong.
#pragma once

#include <gtest/gtest.h>

#include <cstdio>
#include <string>

#include <nlohmann/json.hpp>

#include "internal.hpp"

namespace record_edit {

// The record's JSON with its checksum made anew (as the writer makes it:
// crc32 of the compact dump without the checksum).
inline std::string rechecksum(nlohmann::json j) {
    j.erase("checksum");
    char hex[16];
    std::snprintf(hex, sizeof hex, "%08x", static_cast<unsigned>(meshmark::detail::crc32(j.dump())));
    j["checksum"] = std::string("crc32:") + hex;
    return j.dump(1);
}

// An edited record (checksum made anew) is refused as invalid, naming `needle`.
inline void expect_refused(const nlohmann::json& j, const char* needle) {
    try {
        meshmark::Record::from_json(rechecksum(j));
        ADD_FAILURE() << "record accepted: " << needle;
    } catch (const meshmark::Error& e) {
        EXPECT_EQ(e.code(), meshmark::Status::invalid_record);
        EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    }
}

}  // namespace record_edit
