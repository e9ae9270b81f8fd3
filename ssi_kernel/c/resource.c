/* Reading a model's resource file (see resource.h). */
#include "resource.h"

#include <stdio.h>
#include <stdlib.h>

#include "model.h"

char *res_read_file(const char *path, char *msg)
{
    FILE *f = fopen(path, "rb");
    char *text = NULL;
    long size;
    if (!f) {
        snprintf(msg, MODEL_MSG, "cannot open the resource %.400s", path);
        return NULL;
    }
    if (fseek(f, 0, SEEK_END) == 0 && (size = ftell(f)) >= 0 && fseek(f, 0, SEEK_SET) == 0) {
        text = (char *)malloc((size_t)size + 1);
        if (text && fread(text, 1, (size_t)size, f) == (size_t)size) {
            text[size] = '\0';
        } else {
            free(text);
            text = NULL;
        }
    }
    fclose(f);
    if (!text) snprintf(msg, MODEL_MSG, "cannot read the resource %.400s", path);
    return text;
}

static int space(char c) { return c == ' ' || c == '\n' || c == '\r' || c == '\t'; }

char *res_token(char **p)
{
    char *s = *p, *t;
    while (space(*s)) s++;
    if (!*s) return NULL;
    t = s;
    while (*s && !space(*s)) s++;
    if (*s) *s++ = '\0';
    *p = s;
    return t;
}
