/* The FMI 2.0 logger callback (fmi2CallbackLogger) is variadic: the message is a printf
 * format with its arguments. Stable Rust cannot define a variadic function, so this shim
 * formats the message with vsnprintf and hands the text to the plant's Rust logger
 * (hil_fmu_log in plant/src/fmu/log.rs). Messages longer than the buffer are truncated. */
#include <stdarg.h>
#include <stddef.h>
#include <stdio.h>

void hil_fmu_log(void *env, const char *instance, int status, const char *category,
                 const char *message);

void hil_fmi2_logger(void *env, const char *instance, int status, const char *category,
                     const char *format, ...) {
    char buf[2048];
    va_list ap;
    if (format == NULL) {
        buf[0] = '\0';
    } else {
        va_start(ap, format);
        vsnprintf(buf, sizeof buf, format, ap);
        va_end(ap);
    }
    hil_fmu_log(env, instance, status, category, buf);
}
