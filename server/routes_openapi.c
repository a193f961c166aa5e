/* spflowd: GET /api/v1/openapi.json -- the OpenAPI 3.1 description of the
 * API (server/openapi.json, embedded at build time by server/embed.cmake).
 * tests/server/test_openapi.py checks that every route of the table in
 * http.c is described and that real responses validate against it. */
#include <stddef.h>

#include "srv.h"

extern const char srv_openapi_json[];
extern const size_t srv_openapi_json_len;

enum MHD_Result srv_h_openapi(srv_req *r) {
  return srv_reply_text(r, MHD_HTTP_OK, "application/json; charset=utf-8", srv_openapi_json,
                        srv_openapi_json_len);
}
