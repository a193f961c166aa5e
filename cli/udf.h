/* A reader for OCTA's UDF text format, the subset KAPSEL's input files use.
 *
 * A UDF file has definition sections (\begin{def} or \begin{global_def}:
 * `name: type "description"`, `name[]: type` arrays, `class Name: type`,
 * with types int, float, double, string, bool, `select {'a','b'}`, a
 * struct `{field ...}` or a class name, each optionally followed by a unit
 * `[..]`) and data sections (\begin{data}: `name: value`, where a value is
 * a number, a quoted string, `{v v ...}` for a struct -- the fields in
 * definition order -- or `[v v ...]` for an array; commas are optional).
 * \include{"file"} pulls in another file (KAPSEL's inputs include
 * define.udf), relative to the including file.  \begin{header} and
 * \begin{unit} sections are skipped.
 *
 * The data are bound to the definitions and returned as one JSON object:
 * structs become objects, arrays arrays, select values strings.
 */
#ifndef SPFLOW_CLI_UDF_H
#define SPFLOW_CLI_UDF_H

#include <cjson/cJSON.h>
#include <stddef.h>

/* Read PATH (and what it includes).  NULL on failure, with a message
 * naming the file and line in msg. */
cJSON *sp_udf_read(const char *path, char *msg, size_t msgn);

#endif
