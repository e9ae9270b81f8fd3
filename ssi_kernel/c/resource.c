/* Reading a model's resource file (see resource.h). */
#include "resource.h"

#include <ctype.h>
#include <locale.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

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

/* the decimal separator of the current LC_NUMERIC ('.' in the C locale) */
static char decimal_point(void)
{
    const struct lconv *lc = localeconv();
    return (lc && lc->decimal_point && lc->decimal_point[0]) ? lc->decimal_point[0] : '.';
}

int res_number(const char *token, double *value)
{
    char buf[64], *end;
    const char dp = decimal_point();
    size_t i, len = token ? strlen(token) : 0;
    double v;
    if (!len || len >= sizeof buf) return -1;
    for (i = 0; i <= len; i++) {
        char c = token[i];
        if (c == ',' || (c == dp && dp != '.')) return -1; /* not a number of ours */
        buf[i] = (c == '.') ? dp : c;
    }
    v = strtod(buf, &end);
    if (*end || end == buf || !isfinite(v)) return -1;
    *value = v;
    return 0;
}

void res_decimal_points(char *text)
{
    const char dp = decimal_point();
    size_t i;
    if (dp == '.' || !text) return;
    for (i = 1; text[i] && text[i + 1]; i++)
        if (text[i] == dp && isdigit((unsigned char)text[i - 1]) &&
            isdigit((unsigned char)text[i + 1]))
            text[i] = '.';
}
