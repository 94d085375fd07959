// docs/protocol.md against wire.h's tables: the sizes of section 3, the message table of section
// 5, every payload layout of 5.1-5.9 row by row (offset, size, field name, integer width), and
// the enumerations written into the layouts (forms, float formats, NAK reasons, board states,
// the ERROR code table). The tables are the one definition in the code; this keeps the page
// equal to them. Also: the names the tables give (wire_names.c).
#include <gtest/gtest.h>

#include <algorithm>
#include <cctype>
#include <fstream>
#include <map>
#include <regex>
#include <set>
#include <string>
#include <vector>

#include "wire.h"

namespace {

std::vector<std::string> doc_lines() {
    std::ifstream in(RIG_PROTOCOL_MD);
    std::vector<std::string> lines;
    for (std::string l; std::getline(in, l);) lines.push_back(l);
    return lines;
}

std::string trim(const std::string& s) {
    const auto a = s.find_first_not_of(" \t");
    if (a == std::string::npos) return {};
    const auto b = s.find_last_not_of(" \t");
    return s.substr(a, b - a + 1);
}

// Cells of a markdown table row ("\|" inside a cell is not a separator).
std::vector<std::string> cells(const std::string& row) {
    std::vector<std::string> out;
    std::string cur;
    for (std::size_t i = 1; i < row.size(); ++i) {
        if (row[i] == '\\' && i + 1 < row.size() && row[i + 1] == '|') {
            cur += '|';
            ++i;
        } else if (row[i] == '|') {
            out.push_back(trim(cur));
            cur.clear();
        } else {
            cur += row[i];
        }
    }
    return out;
}

// The body rows of the n-th table (0-based) after the first line starting with `heading`.
std::vector<std::vector<std::string>> table_after(const std::string& heading, int n = 0) {
    const auto lines = doc_lines();
    std::size_t i = 0;
    while (i < lines.size() && lines[i].rfind(heading, 0) != 0) ++i;
    EXPECT_LT(i, lines.size()) << "no heading '" << heading << "' in protocol.md";
    for (int t = 0; i < lines.size(); ++i) {
        if (lines[i].rfind("|", 0) != 0) continue;
        std::vector<std::vector<std::string>> rows;
        std::size_t j = i;
        for (; j < lines.size() && lines[j].rfind("|", 0) == 0; ++j) {
            if (j == i || lines[j].find("---") != std::string::npos) continue;  // header, separator
            rows.push_back(cells(lines[j]));
        }
        if (t++ == n) return rows;
        i = j;
    }
    ADD_FAILURE() << "no table " << n << " after '" << heading << "'";
    return {};
}

std::string upper(std::string s) {
    for (char& c : s) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
    return s;
}

// ---- the tables, as data ----

struct Field {
    unsigned offset, size;
    std::string name;  // "phi_word[0..3]" for arrays, as the page writes them
    std::string kind;
};

#define ROW_F(name, kind) out.push_back({off, WIRE_W_##kind, #name, #kind}), off += WIRE_W_##kind;
#define ROW_A(name, kind, n)                                                                            \
    out.push_back({off, WIRE_W_##kind * (n), std::string(#name) + "[0.." + std::to_string((n) - 1) + "]", #kind}), \
        off += WIRE_W_##kind * (n);
#define LAYOUT(FIELDS)            \
    [] {                          \
        std::vector<Field> out;   \
        unsigned off = 0;         \
        FIELDS(ROW_F, ROW_A)      \
        (void)off;                \
        return out;               \
    }()

struct Message {
    std::string name;
    unsigned code;
    bool batch;
    unsigned host_len, board_len;
    std::vector<Field> layout;
};

std::vector<Message> messages() {
    std::map<std::string, std::vector<Field>> layouts = {
        {"HELLO", LAYOUT(WIRE_HELLO_FIELDS)},   {"CONFIGURE", LAYOUT(WIRE_CONFIGURE_FIELDS)},
        {"RESET", {}},                          {"SAMPLES", LAYOUT(WIRE_SAMPLES_FIELDS)},
        {"FILTERED", LAYOUT(WIRE_FILTERED_FIELDS)}, {"ACK", LAYOUT(WIRE_ACK_FIELDS)},
        {"NAK", LAYOUT(WIRE_NAK_FIELDS)},       {"ERROR", LAYOUT(WIRE_ERROR_FIELDS)},
        {"STATUS", LAYOUT(WIRE_STATUS_FIELDS)}};
    std::vector<Message> out;
#define MESSAGE(NAME, code, batch, host_len, board_len) \
    out.push_back({#NAME, code, batch != 0, host_len, board_len, layouts.at(#NAME)});
    WIRE_MESSAGE_TYPES(MESSAGE)
#undef MESSAGE
    return out;
}

struct Value {
    unsigned code;
    std::string text;
};
#define VALUE(NAME, cxx, code, text) {code, text},
const std::map<std::string, std::vector<Value>> kEnumerations = {
    {"FORM", {WIRE_FORMS(VALUE)}},
    {"FLOAT", {WIRE_FLOAT_FORMATS(VALUE)}},
    {"NAK", {WIRE_NAK_REASONS(VALUE)}},
    {"STATE", {WIRE_BOARD_STATES(VALUE)}},
    {"ERR", {WIRE_ERROR_CODES(VALUE)}},
};
#undef VALUE

std::string length_text(bool batch, unsigned len) {
    return batch ? std::to_string(len) + " + 4 count" : std::to_string(len);
}

}  // namespace

TEST(WireVocabulary, SizesOfSection3AreTheMacros) {
    const std::map<std::string, unsigned> macros = {{"`WIRE_HEADER_LEN`", WIRE_HEADER_LEN},
                                                    {"`WIRE_CRC_LEN`", WIRE_CRC_LEN},
                                                    {"`WIRE_MAX_PAYLOAD`", WIRE_MAX_PAYLOAD},
                                                    {"`WIRE_MAX_FRAME`", WIRE_MAX_FRAME},
                                                    {"`WIRE_MAX_ENCODED`", WIRE_MAX_ENCODED}};
    std::set<std::string> seen;
    for (const auto& row : table_after("## 3. Framing")) {
        ASSERT_EQ(row.size(), 3u);
        ASSERT_TRUE(macros.count(row[2])) << row[2];
        EXPECT_EQ(std::stoul(row[1]), macros.at(row[2])) << row[0];
        seen.insert(row[2]);
    }
    EXPECT_EQ(seen.size(), macros.size());
}

TEST(WireVocabulary, MessageTableIsTheTypesTable) {
    std::map<std::string, std::set<std::string>> doc;  // "0x01 HELLO" -> {"host -> board: 0", ...}
    for (const auto& row : table_after("## 5. Messages")) {
        ASSERT_GE(row.size(), 4u);
        doc[row[0] + " " + row[1]].insert(row[2] + ": " + row[3]);
    }
    std::set<std::string> expected_keys;
    for (const Message& m : messages()) {
        char code[8];
        std::snprintf(code, sizeof code, "0x%02X", m.code);
        const std::string key = std::string(code) + " " + m.name;
        expected_keys.insert(key);
        std::set<std::string> sides;
        if (m.host_len != WIRE_LEN_NONE) sides.insert("host -> board: " + length_text(m.batch, m.host_len));
        if (m.board_len != WIRE_LEN_NONE) sides.insert("board -> host: " + length_text(m.batch, m.board_len));
        EXPECT_EQ(doc[key], sides) << key;
        EXPECT_STREQ(wire_type_name(m.code), m.name.c_str());
    }
    for (const auto& [key, sides] : doc) EXPECT_TRUE(expected_keys.count(key)) << "protocol.md lists " << key;
    EXPECT_EQ(messages().size(), static_cast<std::size_t>(WIRE_TYPE_END - WIRE_HELLO));
}

TEST(WireVocabulary, EveryPayloadLayoutIsItsFieldTable) {
    const std::map<std::string, std::string> int_width = {{"u8", "1"}, {"u16", "2"}, {"u32", "4"}};
    for (const Message& m : messages()) {
        SCOPED_TRACE(m.name);
        const bool board_sends = m.board_len != WIRE_LEN_NONE && (m.host_len == WIRE_LEN_NONE || m.host_len == 0);
        const unsigned len = board_sends ? m.board_len : m.host_len;
        // the heading states the direction and the length: "### 5.1 HELLO (board -> host), 21 bytes"
        const std::regex heading("^### 5\\.[0-9] " + m.name + " \\((host|board) -> (board|host)\\), (.*) bytes?$");
        std::string heading_line;
        for (const auto& l : doc_lines()) {
            std::smatch hm;
            if (!std::regex_match(l, hm, heading)) continue;
            heading_line = l;
            EXPECT_EQ(hm[3].str(), length_text(m.batch, len));
            EXPECT_EQ(hm[1].str(), board_sends ? "board" : "host");
        }
        ASSERT_FALSE(heading_line.empty()) << "no section 5.x for " << m.name;
        if (len == 0 && !m.batch) continue;  // RESET: "Empty payload."
        const auto all = table_after(heading_line);
        std::vector<Field> want = m.layout;
        if (m.batch) want.push_back({len, 0, "words[0..count-1]", "WORDS"});
        ASSERT_EQ(all.size(), want.size());
        for (std::size_t i = 0; i < want.size(); ++i) {
            const auto& row = all[i];
            ASSERT_EQ(row.size(), 4u);
            EXPECT_EQ(row[0], std::to_string(want[i].offset)) << row[2];
            EXPECT_EQ(row[1], want[i].kind == "WORDS" ? "4 count" : std::to_string(want[i].size)) << row[2];
            EXPECT_EQ(row[2], want[i].name);
            // an integer field's meaning starts with its width, "u8, ...", and that is its size
            const std::string type = row[3].substr(0, row[3].find(','));
            if (int_width.count(type)) {
                EXPECT_EQ(int_width.at(type), row[1]) << row[2];
                EXPECT_TRUE(want[i].kind != "WORD") << row[2] << " is a C3x word in wire.h, an integer on the page";
            } else {
                EXPECT_TRUE(want[i].kind == "WORD" || want[i].kind == "WORDS") << row[2] << ": the page gives no width";
            }
            // an enumerated field lists its values "N = NAME": exactly the table's
            const auto e = kEnumerations.find(want[i].kind);
            if (e != kEnumerations.end() && e->first != "ERR") {
                std::set<std::string> doc_values, table_values;
                const std::regex pair("([0-9]+) = ([A-Za-z0-9_]+)");
                for (std::sregex_iterator it(row[3].begin(), row[3].end(), pair), end; it != end; ++it)
                    doc_values.insert((*it)[1].str() + " " + upper((*it)[2].str()));
                for (const Value& v : e->second) table_values.insert(std::to_string(v.code) + " " + upper(v.text));
                EXPECT_EQ(doc_values, table_values) << row[2];
            }
        }
    }
}

TEST(WireVocabulary, ErrorCodeTableIsTheCodesTable) {
    std::vector<std::string> doc, table;
    for (const auto& row : table_after("### 5.8 ERROR", 1)) doc.push_back(row[0] + " " + row[1]);
    for (const Value& v : kEnumerations.at("ERR")) table.push_back(std::to_string(v.code) + " " + v.text);
    EXPECT_EQ(doc, table);
}

TEST(WireVocabulary, NamesComeFromTheTables) {
    EXPECT_STREQ(wire_type_name(WIRE_FILTERED), "FILTERED");
    EXPECT_STREQ(wire_type_name(0x42), "unknown");
    EXPECT_STREQ(wire_float_format_name(WIRE_FLOAT_DOUBLE), "double");
    EXPECT_STREQ(wire_float_format_name(0), "unknown");
    EXPECT_STREQ(wire_form_name(WIRE_FORM_STEADY), "steady");
    EXPECT_STREQ(wire_nak_name(WIRE_NAK_STALE), "STALE");
    EXPECT_STREQ(wire_error_name(WIRE_ERR_NUMERIC), "NUMERIC");
    EXPECT_STREQ(wire_error_name(99), "unknown");
    EXPECT_STREQ(wire_state_name(WIRE_STATE_UNCONFIGURED), "UNCONFIGURED");
    EXPECT_STREQ(wire_result_name(WIRE_E_CRC), "CRC error");
    EXPECT_STREQ(wire_result_name(WIRE_OK), "ok");
    EXPECT_STREQ(wire_result_name(-100), "unknown result");
    // every value of every table has a name of its own
    for (const auto& [table, values] : kEnumerations) {
        std::set<std::string> texts;
        for (const Value& v : values) EXPECT_TRUE(texts.insert(v.text).second) << table << " " << v.text;
    }
}

TEST(WireVocabulary, LengthsSumTheFieldTables) {
    // independent figures: the byte counts of docs/protocol.md section 5's headings
    EXPECT_EQ(WIRE_LEN_HELLO, 21u);
    EXPECT_EQ(WIRE_LEN_CONFIGURE, 75u);
    EXPECT_EQ(WIRE_LEN_SAMPLES(0u), 6u);
    EXPECT_EQ(WIRE_LEN_FILTERED(128u), 522u);
    EXPECT_EQ(WIRE_LEN_ACK, 1u);
    EXPECT_EQ(WIRE_LEN_NAK, 5u);
    EXPECT_EQ(WIRE_LEN_ERROR, 5u);
    EXPECT_EQ(WIRE_LEN_STATUS, 25u);
    EXPECT_LE(WIRE_LEN_FILTERED(WIRE_MAX_SAMPLES), WIRE_MAX_PAYLOAD);
}
