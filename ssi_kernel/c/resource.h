/* Reading a model's resource file (plain text, whitespace-separated tokens). */
#ifndef SSI_RESOURCE_H
#define SSI_RESOURCE_H

/* The whole file at path, NUL-terminated (free it), or NULL with a message in msg
 * (MODEL_MSG bytes) naming the file. */
char *res_read_file(const char *path, char *msg);

/* The next whitespace-separated token of *p, NUL-terminated in place; NULL at the end. */
char *res_token(char **p);

#endif
