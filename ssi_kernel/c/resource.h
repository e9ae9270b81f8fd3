/* Reading a model's resource file (plain text, whitespace-separated tokens). */
#ifndef SSI_RESOURCE_H
#define SSI_RESOURCE_H

#include "model.h"

/* The whole file at path, NUL-terminated (free it), or NULL with a message in msg
 * (MODEL_MSG bytes) naming the file. */
SSI_HIDDEN char *res_read_file(const char *path, char *msg);

/* The next whitespace-separated token of *p, NUL-terminated in place; NULL at the end. */
SSI_HIDDEN char *res_token(char **p);

/* strtod of a number written with a decimal point '.', whatever the host's LC_NUMERIC
 * (a host in a locale with a decimal comma made strtod stop at the '.'): 0 and *value on
 * success, -1 if the token is not entirely a finite number. */
SSI_HIDDEN int res_number(const char *token, double *value);

/* In a message just formatted, the locale's decimal separator between two digits back to
 * '.', so that numbers read the same in every locale. */
SSI_HIDDEN void res_decimal_points(char *text);

#endif
