/*
 * wire_names.c - the names of the wire's values, generated from wire.h's tables (C89).
 * Host-side: logs, traces and messages. The board build need not link this file.
 */
#include "wire.h"

#define NAME_OF_TYPE(NAME, code, batch, host_len, board_len) case WIRE_##NAME: return #NAME;
#define NAME_OF_VALUE(NAME, cxx, code, text) case code: return text;
#define NAME_OF_RESULT(NAME, code, text) case code: return text;

const char *wire_type_name(unsigned type)
{
    switch (type) {
    WIRE_MESSAGE_TYPES(NAME_OF_TYPE)
    default: return "unknown";
    }
}

const char *wire_float_format_name(unsigned float_format)
{
    switch (float_format) {
    WIRE_FLOAT_FORMATS(NAME_OF_VALUE)
    default: return "unknown";
    }
}

const char *wire_form_name(unsigned form)
{
    switch (form) {
    WIRE_FORMS(NAME_OF_VALUE)
    default: return "unknown";
    }
}

const char *wire_nak_name(unsigned reason)
{
    switch (reason) {
    WIRE_NAK_REASONS(NAME_OF_VALUE)
    default: return "unknown";
    }
}

const char *wire_error_name(unsigned code)
{
    switch (code) {
    WIRE_ERROR_CODES(NAME_OF_VALUE)
    default: return "unknown";
    }
}

const char *wire_state_name(unsigned state)
{
    switch (state) {
    WIRE_BOARD_STATES(NAME_OF_VALUE)
    default: return "unknown";
    }
}

const char *wire_result_name(int result)
{
    switch (result) {
    WIRE_RESULTS(NAME_OF_RESULT)
    default: return "unknown result";
    }
}
