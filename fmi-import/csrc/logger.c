/*
 * The FMI 2.0 logger callback is C-variadic:
 *
 *   void logger(fmi2ComponentEnvironment env, fmi2String instanceName,
 *               fmi2Status status, fmi2String category,
 *               fmi2String message, ...);
 *
 * Stable Rust cannot define a variadic function, so this shim does the
 * printf-style formatting and hands the finished message to a non-variadic
 * Rust function.
 *
 * That function is found through the component environment rather than by
 * symbol name: the importer passes a pointer to its per-instance
 * `LogContext` (src/logger.rs), a #[repr(C)] struct whose first field is
 * the delivery function. This keeps the C archive free of references into
 * the Rust crate, so link order never matters.
 */
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>

/* fmi2Status is a C enum, passed as int on every supported ABI. */
typedef void (*fmi_import_deliver_fn)(void *env, const char *instance_name,
                                      int status, const char *category,
                                      const char *message);

/* The leading part of src/logger.rs's LogContext. */
struct fmi_import_log_context {
    fmi_import_deliver_fn deliver;
};

static void deliver(void *env, const char *instance_name, int status,
                    const char *category, const char *text)
{
    if (env == NULL) {
        /* Not routable to an instance (the FMU did not echo our
         * environment pointer): keep the message rather than drop it. */
        fprintf(stderr, "[FMU %s] %s: %s\n",
                instance_name ? instance_name : "?",
                category ? category : "", text);
        return;
    }
    ((struct fmi_import_log_context *)env)
        ->deliver(env, instance_name, status, category, text);
}

void fmi_import_logger(void *env, const char *instance_name, int status,
                       const char *category, const char *message, ...)
{
    char small[512];
    char *text = small;
    char *heap = NULL;
    va_list args, measure;

    if (message == NULL) {
        deliver(env, instance_name, status, category, "");
        return;
    }

    va_start(args, message);
    /* vsnprintf consumes its va_list, so measure on a copy. */
    va_copy(measure, args);
    int needed = vsnprintf(small, sizeof small, message, measure);
    va_end(measure);

    if (needed < 0) {
        /* Broken format string: deliver it unformatted rather than nothing. */
        text = (char *)message;
    } else if ((size_t)needed >= sizeof small) {
        heap = malloc((size_t)needed + 1);
        if (heap != NULL) {
            vsnprintf(heap, (size_t)needed + 1, message, args);
            text = heap;
        }
        /* On allocation failure the truncated text in `small` is delivered. */
    }
    va_end(args);

    deliver(env, instance_name, status, category, text);
    free(heap);
}
