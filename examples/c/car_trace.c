/*
 * car_trace: drives antislip's car unit through a recorded sensor trace
 * and writes every period's outputs, each float as the 16 hex digits of
 * its IEEE-754 bits (so a comparison is bit for bit).
 *
 *   car_trace SCENARIO.toml TRACE.txt > OUTPUTS.txt
 *
 * SCENARIO.toml configures the car (antislip_car_f64_from_scenario, what
 * `antislip run` runs); TRACE.txt has one line per control period (lines
 * starting with '#' are comments):
 *
 *   time ws[8] applied[8] accel ground gradient vspeed demand curve   (hex bits)
 *   demand_kind applied_mask has_accel has_ground has_gradient has_vspeed (decimal)
 *
 * Each output line: the car's torque commands, demand torques and unit
 * torques (axle_count each), v, v-bar, Var v, b, the radius ratios
 * (axle_count) (hex bits); follows[axle_count], the health masks (the
 * calibrating mask last), axles_used, ground_speed_used, has_reference_speed
 * (decimal); then per axle its unit's torque, slip, target, reference,
 * adhesion force, optimum, peak mu, sliding variable (hex bits) and
 * estimation, active_limit, fallback, failsafe, cut_out (decimal).
 *
 * Build (see crates/capi/README.md): cc -std=c99 -Wall -Wextra -pedantic
 *   -Icrates/capi/include examples/c/car_trace.c target/debug/libantislip_capi.a
 *   -lpthread -ldl -lm -o car_trace
 */
#define ANTISLIP_HOST 1
#define ANTISLIP_TOML 1
#include "antislip.h"

#include <inttypes.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static void fail(const char *what, const char *detail) {
    fprintf(stderr, "car_trace: %s: %s\n", what, detail);
    exit(1);
}

static void check(AntislipStatus status, const char *what) {
    if (status != ANTISLIP_STATUS_OK) {
        fail(what, antislip_last_error_message());
    }
}

static double from_bits(uint64_t bits) {
    double x;
    memcpy(&x, &bits, sizeof x);
    return x;
}

static void put_bits(double x) {
    uint64_t bits;
    memcpy(&bits, &x, sizeof bits);
    printf(" %016" PRIx64, bits);
}

/* The next whitespace-separated number of the line at *p, in `base`. */
static unsigned long long next(char **p, int base, long line) {
    char *end;
    unsigned long long value = strtoull(*p, &end, base);
    if (end == *p) {
        char where[64];
        snprintf(where, sizeof where, "line %ld", line);
        fail(where, "a number is missing or malformed");
    }
    *p = end;
    return value;
}

static double next_f64(char **p, long line) { return from_bits(next(p, 16, line)); }

static char *read_file(const char *path, size_t *len) {
    FILE *f = fopen(path, "rb");
    if (!f) fail(path, "cannot open");
    size_t cap = 1 << 16, n = 0;
    char *text = malloc(cap);
    if (!text) fail(path, "out of memory");
    size_t got;
    while ((got = fread(text + n, 1, cap - n, f)) > 0) {
        n += got;
        if (n == cap) {
            cap *= 2;
            text = realloc(text, cap);
            if (!text) fail(path, "out of memory");
        }
    }
    fclose(f);
    *len = n;
    return text;
}

int main(int argc, char **argv) {
    if (argc != 3) {
        fprintf(stderr, "usage: car_trace SCENARIO.toml TRACE.txt > OUTPUTS.txt\n");
        return 2;
    }
    size_t len;
    char *scenario = read_file(argv[1], &len);
    AntislipCarF64 *car = NULL;
    check(antislip_car_f64_from_scenario(scenario, len, &car), argv[1]);
    free(scenario);
    uint32_t n = antislip_car_f64_axle_count(car);

    FILE *trace = fopen(argv[2], "r");
    if (!trace) fail(argv[2], "cannot open");
    static char line[8192];
    long number = 0;
    while (fgets(line, sizeof line, trace)) {
        number++;
        if (line[0] == '#' || line[0] == '\n') continue;
        char *p = line;
        AntislipCarInputF64 in;
        check(antislip_car_f64_input_default(&in), "input_default");
        in.time_s = next_f64(&p, number);
        for (int i = 0; i < ANTISLIP_MAX_AXLES; i++) in.wheel_speeds_rad_s[i] = next_f64(&p, number);
        for (int i = 0; i < ANTISLIP_MAX_AXLES; i++) in.applied_torques_n_m[i] = next_f64(&p, number);
        in.acceleration_m_s2 = next_f64(&p, number);
        in.ground_speed_m_s = next_f64(&p, number);
        in.gradient = next_f64(&p, number);
        in.vehicle_speed_m_s = next_f64(&p, number);
        in.demand_value = next_f64(&p, number);
        in.curve_resistance_n = next_f64(&p, number);
        in.demand_kind = (uint32_t)next(&p, 10, number);
        in.applied_torques_mask = (uint8_t)next(&p, 10, number);
        in.has_acceleration = (uint8_t)next(&p, 10, number);
        in.has_ground_speed = (uint8_t)next(&p, 10, number);
        in.has_gradient = (uint8_t)next(&p, 10, number);
        in.has_vehicle_speed = (uint8_t)next(&p, 10, number);

        AntislipCarOutputF64 out;
        check(antislip_car_f64_update(car, &in, &out), "update");
        for (uint32_t i = 0; i < n; i++) put_bits(out.torque_commands_n_m[i]);
        for (uint32_t i = 0; i < n; i++) put_bits(out.demand_torques_n_m[i]);
        for (uint32_t i = 0; i < n; i++) put_bits(out.unit_torques_n_m[i]);
        put_bits(out.speed_m_s);
        put_bits(out.speed_bound_m_s);
        put_bits(out.speed_variance_m2_s2);
        put_bits(out.bias_m_s2);
        for (uint32_t i = 0; i < n; i++) put_bits(out.radius_ratios[i]);
        for (uint32_t i = 0; i < n; i++) printf(" %u", (unsigned)out.follows[i]);
        printf(" %u %u %u %u %u %u %u %u %u %u %u", (unsigned)out.health.speed,
               (unsigned)out.health.tacho_faults, (unsigned)out.health.frozen_tachos,
               (unsigned)out.health.released, (unsigned)out.health.fallback,
               (unsigned)out.health.failsafe, (unsigned)out.health.cut_out,
               (unsigned)out.health.calibrating,
               (unsigned)out.axles_used, (unsigned)out.ground_speed_used,
               (unsigned)out.has_reference_speed);
        for (uint32_t i = 0; i < n; i++) {
            AntislipAxleOutputF64 a;
            check(antislip_car_f64_axle_output(car, i, &a), "axle_output");
            put_bits(a.torque_n_m);
            put_bits(a.slip_velocity_m_s);
            put_bits(a.target_m_s);
            put_bits(a.reference_m_s);
            put_bits(a.adhesion_force_n);
            put_bits(a.optimum_m_s);
            put_bits(a.peak_mu);
            put_bits(a.sliding_variable_m_s);
            printf(" %u %u %u %u %u", (unsigned)a.estimation, (unsigned)a.active_limit,
                   (unsigned)a.fallback, (unsigned)a.failsafe, (unsigned)a.cut_out);
        }
        putchar('\n');
    }
    if (ferror(trace)) fail(argv[2], "read error");
    fclose(trace);
    antislip_car_f64_free(car);
    return 0;
}
