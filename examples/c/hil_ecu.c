/*
 * hil_ecu: antislip's car unit, through the C ABI, as the outside
 * controller of the HiL bench (`antislip hil`): it speaks the frame map of
 * docs/hil-frames.md over UDP on 127.0.0.1 (POSIX sockets), as
 * `antislip ecu` does, and serves one bench run.
 *
 *   hil_ecu SCENARIO.toml PORT [IDLE_S]
 *
 * SCENARIO.toml configures the car (antislip_car_f64_from_scenario, what
 * `antislip run` runs). It listens on 127.0.0.1:PORT and answers whoever
 * sent last: PING with PONG, each period's sense datagram with the command
 * datagram (sync echoing k, status, v-hat, v-bar, calibrating, the torque
 * commands, demand torques, reference slips, and every axle's estimate
 * every period), until the bench's END frame (exit 0) or nothing for
 * IDLE_S seconds (default 60; exit 1). A datagram off the map is reported
 * on stderr and not answered (the bench's watchdog sees a missing reply).
 *
 * Build (see crates/capi/README.md): cc -std=c99 -Wall -Wextra -pedantic
 *   -Icrates/capi/include examples/c/hil_ecu.c target/debug/libantislip_capi.a
 *   -lpthread -ldl -lm -o hil_ecu
 */
#define _POSIX_C_SOURCE 200809L
#define ANTISLIP_HOST 1
#define ANTISLIP_TOML 1
#include "antislip.h"

#include <arpa/inet.h>
#include <errno.h>
#include <netinet/in.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <sys/time.h>
#include <sys/types.h>

/* The frame map's identifiers (docs/hil-frames.md). */
enum {
    SENSE_SYNC = 0x100,
    TIME = 0x101,
    ACCELEROMETER = 0x102,
    GROUND_SPEED = 0x103,
    VEHICLE_SPEED = 0x104,
    GRADIENT = 0x105,
    CURVE_RESISTANCE = 0x106,
    WHEEL_SPEED_BASE = 0x110,
    APPLIED_TORQUE_BASE = 0x120,
    DEMAND_BASE = 0x300,
    END = 0x7F0,
    PING = 0x7F1,
    PONG = 0x7F2,
    COMMAND_SYNC = 0x080,
    STATUS = 0x081,
    SPEED_ESTIMATE = 0x082,
    SPEED_BOUND = 0x083,
    ESTIMATE_SYNC = 0x084,
    CALIBRATING = 0x085,
    TORQUE_COMMAND_BASE = 0x090,
    DEMAND_TORQUE_BASE = 0x0A0,
    REFERENCE_SLIP_BASE = 0x0B0,
    OPTIMUM_BASE = 0x0C0,
    PEAK_MU_BASE = 0x0C8,
    PARAMETER_BASE = 0x0D0,
    REJECTED_BASE = 0x0F0
};

/* One frame in a datagram: Linux's struct can_frame layout, 16 bytes. */
#define WIRE 16
/* A sense unit has at most 23 frames and a demand; a reply at most 86
 * (eight axles, every estimate). */
#define MAX_FRAMES 64
#define MAX_REPLY 96

typedef struct {
    uint16_t id;
    uint8_t dlc;
    uint8_t data[8];
} Frame;

static void fail(const char *what, const char *detail) {
    fprintf(stderr, "hil_ecu: %s: %s\n", what, detail);
    exit(2);
}

static char *read_file(const char *path, size_t *len) {
    FILE *f = fopen(path, "rb");
    if (!f) fail(path, "cannot open");
    size_t cap = 1 << 16, n = 0, got;
    char *text = malloc(cap);
    if (!text) fail(path, "out of memory");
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

static uint32_t u32_le(const uint8_t *b) {
    return (uint32_t)b[0] | (uint32_t)b[1] << 8 | (uint32_t)b[2] << 16 | (uint32_t)b[3] << 24;
}

static void put_u32_le(uint8_t *b, uint32_t v) {
    for (int i = 0; i < 4; i++) b[i] = (uint8_t)(v >> (8 * i));
}

/* A binary64 from 8 little-endian bytes, bit for bit (NaN payloads too). */
static double f64_le(const uint8_t *b) {
    uint64_t bits = 0;
    for (int i = 0; i < 8; i++) bits |= (uint64_t)b[i] << (8 * i);
    double x;
    memcpy(&x, &bits, sizeof x);
    return x;
}

/* The reply under construction. */
typedef struct {
    Frame frames[MAX_REPLY];
    int count;
} Reply;

static Frame *push(Reply *r, uint16_t id, uint8_t dlc) {
    Frame *f = &r->frames[r->count++];
    memset(f, 0, sizeof *f);
    f->id = id;
    f->dlc = dlc;
    return f;
}

static void push_f64(Reply *r, uint16_t id, double value) {
    uint64_t bits;
    memcpy(&bits, &value, sizeof bits);
    Frame *f = push(r, id, 8);
    for (int i = 0; i < 8; i++) f->data[i] = (uint8_t)(bits >> (8 * i));
}

static void push_u64(Reply *r, uint16_t id, uint64_t value) {
    Frame *f = push(r, id, 8);
    for (int i = 0; i < 8; i++) f->data[i] = (uint8_t)(value >> (8 * i));
}

/*
 * Decodes one period's sense frames into `in` (its demand already set):
 * 0 on success, else a message. Each announced frame must appear once.
 */
static const char *decode_sense(const Frame *frames, int count, uint32_t axles,
                                AntislipCarInputF64 *in, uint32_t *seq) {
    if (count == 0 || frames[0].id != SENSE_SYNC || frames[0].dlc != 8)
        return "the period's frames do not start with SENSE_SYNC 0x100";
    const uint8_t *d = frames[0].data;
    *seq = u32_le(d);
    if (d[4] != axles) return "the sync frame's axle count is not the car's";
    uint8_t present = d[5], applied = d[6];
    if (present & ~0x0F || (applied >> axles) != 0) return "the sync frame announces unknown frames";
    in->has_acceleration = (present & 1) != 0;
    in->has_ground_speed = (present & 2) != 0;
    in->has_vehicle_speed = (present & 4) != 0;
    in->has_gradient = (present & 8) != 0;
    in->applied_torques_mask = applied;
    /* Bits of the frames still to come: 0 time, 1 W, 2-5 the optional
     * readings, 8+i tacho i, 16+i applied torque i. */
    uint32_t want = 1u | 2u | (uint32_t)present << 2;
    for (uint32_t i = 0; i < axles; i++) want |= 1u << (8 + i);
    want |= (uint32_t)applied << 16;
    for (int k = 1; k < count; k++) {
        const Frame *f = &frames[k];
        if (f->dlc != 8) return "a sense frame without 8 data bytes";
        double v = f64_le(f->data);
        uint32_t bit;
        if (f->id == TIME) {
            bit = 1u;
            in->time_s = v;
        } else if (f->id == CURVE_RESISTANCE) {
            bit = 2u;
            in->curve_resistance_n = v;
        } else if (f->id >= ACCELEROMETER && f->id <= GRADIENT) {
            /* The present bits' order: accelerometer, ground, vehicle, gradient. */
            switch (f->id) {
            case ACCELEROMETER: bit = 1u << 2; in->acceleration_m_s2 = v; break;
            case GROUND_SPEED: bit = 1u << 3; in->ground_speed_m_s = v; break;
            case VEHICLE_SPEED: bit = 1u << 4; in->vehicle_speed_m_s = v; break;
            default: bit = 1u << 5; in->gradient = v; break;
            }
        } else if (f->id >= WHEEL_SPEED_BASE && f->id < WHEEL_SPEED_BASE + axles) {
            bit = 1u << (8 + (f->id - WHEEL_SPEED_BASE));
            in->wheel_speeds_rad_s[f->id - WHEEL_SPEED_BASE] = v;
        } else if (f->id >= APPLIED_TORQUE_BASE && f->id < APPLIED_TORQUE_BASE + axles) {
            bit = 1u << (16 + (f->id - APPLIED_TORQUE_BASE));
            in->applied_torques_n_m[f->id - APPLIED_TORQUE_BASE] = v;
        } else {
            return "a frame not in the map";
        }
        if (!(want & bit)) return "a frame not announced, or repeated";
        want &= ~bit;
    }
    return want ? "an announced frame is missing" : NULL;
}

/* The command datagram for period `seq` from the car's outputs. */
static void encode_reply(const AntislipCarF64 *car, uint32_t axles, uint32_t seq,
                         const AntislipCarOutputF64 *out, Reply *r) {
    AntislipAxleOutputF64 a[ANTISLIP_MAX_AXLES];
    uint8_t fallback = 0, periods = 0, updated = 0, all = 0;
    for (uint32_t i = 0; i < axles; i++) {
        if (antislip_car_f64_axle_output(car, i, &a[i]) != ANTISLIP_STATUS_OK)
            fail("axle_output", antislip_last_error_message());
        fallback |= (uint8_t)((a[i].fallback != 0) << i);
        periods |= (uint8_t)((a[i].estimation != ANTISLIP_ESTIMATION_SKIPPED) << i);
        updated |= (uint8_t)((a[i].estimation == ANTISLIP_ESTIMATION_UPDATED) << i);
        all |= (uint8_t)(1u << i);
    }
    const AntislipCarHealth *h = &out->health;
    r->count = 0;
    Frame *sync = push(r, COMMAND_SYNC, 8);
    put_u32_le(sync->data, seq);
    sync->data[4] = (uint8_t)axles;
    sync->data[5] = (uint8_t)((out->has_reference_speed ? 1 : 0) | (h->calibrating ? 2 : 0));
    sync->data[6] = fallback;
    sync->data[7] = all; /* every axle's estimate, every period */
    Frame *status = push(r, STATUS, 8);
    uint8_t s[8] = {h->tacho_faults, h->frozen_tachos, h->released, h->fallback,
                    h->failsafe,     h->cut_out,       (uint8_t)(h->speed & 0xFF),
                    (uint8_t)(h->speed >> 8)};
    memcpy(status->data, s, 8);
    push_f64(r, SPEED_ESTIMATE, out->speed_m_s);
    if (out->has_reference_speed) push_f64(r, SPEED_BOUND, out->speed_bound_m_s);
    if (h->calibrating) push(r, CALIBRATING, 1)->data[0] = h->calibrating;
    for (uint32_t i = 0; i < axles; i++)
        push_f64(r, (uint16_t)(TORQUE_COMMAND_BASE + i), out->torque_commands_n_m[i]);
    for (uint32_t i = 0; i < axles; i++)
        push_f64(r, (uint16_t)(DEMAND_TORQUE_BASE + i), out->demand_torques_n_m[i]);
    for (uint32_t i = 0; i < axles; i++)
        push_f64(r, (uint16_t)(REFERENCE_SLIP_BASE + i), a[i].limited_reference_m_s);
    Frame *es = push(r, ESTIMATE_SYNC, 8);
    es->data[0] = periods;
    es->data[1] = updated;
    for (uint32_t i = 0; i < axles; i++) {
        push_f64(r, (uint16_t)(OPTIMUM_BASE + i), a[i].optimum_m_s);
        push_f64(r, (uint16_t)(PEAK_MU_BASE + i), a[i].peak_mu);
        for (uint32_t j = 0; j < 4; j++)
            push_f64(r, (uint16_t)(PARAMETER_BASE + 8 * j + i), a[i].parameters[j]);
        if (updated & (1u << i))
            push_u64(r, (uint16_t)(REJECTED_BASE + i), a[i].rls_rejected_samples);
    }
}

static void send_frames(int fd, const Frame *frames, int count,
                        const struct sockaddr_in *to) {
    uint8_t bytes[MAX_REPLY * WIRE];
    memset(bytes, 0, sizeof bytes);
    for (int k = 0; k < count; k++) {
        uint8_t *b = bytes + k * WIRE;
        put_u32_le(b, frames[k].id);
        b[4] = frames[k].dlc;
        memcpy(b + 8, frames[k].data, 8);
    }
    if (sendto(fd, bytes, (size_t)count * WIRE, 0, (const struct sockaddr *)to, sizeof *to) < 0)
        fail("sendto", strerror(errno));
}

int main(int argc, char **argv) {
    if (argc < 3 || argc > 4) {
        fprintf(stderr, "usage: hil_ecu SCENARIO.toml PORT [IDLE_S]\n");
        return 2;
    }
    size_t len;
    char *scenario = read_file(argv[1], &len);
    AntislipCarF64 *car = NULL;
    if (antislip_car_f64_from_scenario(scenario, len, &car) != ANTISLIP_STATUS_OK)
        fail(argv[1], antislip_last_error_message());
    free(scenario);
    uint32_t axles = antislip_car_f64_axle_count(car);
    long port = strtol(argv[2], NULL, 10);
    if (port <= 0 || port > 65535) fail(argv[2], "the port is out of range: [1, 65535]");
    double idle_s = argc == 4 ? strtod(argv[3], NULL) : 60.0;
    if (!(idle_s > 0.0)) fail(argv[3], "the idle time is out of range: seconds > 0");

    int fd = socket(AF_INET, SOCK_DGRAM, 0);
    if (fd < 0) fail("socket", strerror(errno));
    struct sockaddr_in here;
    memset(&here, 0, sizeof here);
    here.sin_family = AF_INET;
    here.sin_port = htons((uint16_t)port);
    here.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    if (bind(fd, (struct sockaddr *)&here, sizeof here) < 0) fail("bind", strerror(errno));
    struct timeval idle;
    idle.tv_sec = (time_t)idle_s;
    idle.tv_usec = (suseconds_t)((idle_s - (double)idle.tv_sec) * 1e6);
    if (setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &idle, sizeof idle) < 0)
        fail("setsockopt", strerror(errno));
    fprintf(stderr, "hil_ecu: %u axles, listening on 127.0.0.1:%ld\n", (unsigned)axles, port);

    uint32_t demand_kind = ANTISLIP_DEMAND_RELEASED;
    double demand_value = 0.0;
    unsigned long periods = 0, invalid = 0;
    int ended = 0;
    static uint8_t bytes[MAX_FRAMES * WIRE + 1];
    static Frame frames[MAX_FRAMES], sense[MAX_FRAMES];
    static Reply reply;
    for (;;) {
        struct sockaddr_in from;
        socklen_t from_len = sizeof from;
        ssize_t got = recvfrom(fd, bytes, sizeof bytes, 0, (struct sockaddr *)&from, &from_len);
        if (got < 0) {
            if (errno == EINTR) continue;
            if (errno == EAGAIN || errno == EWOULDBLOCK) break; /* idle */
            fail("recvfrom", strerror(errno));
        }
        if (got % WIRE != 0 || got > MAX_FRAMES * WIRE) {
            invalid++;
            fprintf(stderr, "hil_ecu: a datagram of %ld bytes ignored\n", (long)got);
            continue;
        }
        int count = (int)(got / WIRE), senses = 0, ping = 0, end = 0;
        const char *error = NULL;
        for (int k = 0; k < count; k++) {
            const uint8_t *b = bytes + k * WIRE;
            uint32_t id = u32_le(b);
            if (id > 0x7FF || b[4] > 8) {
                error = "an identifier or DLC out of range";
                break;
            }
            frames[k].id = (uint16_t)id;
            frames[k].dlc = b[4];
            memcpy(frames[k].data, b + 8, 8);
        }
        /* The demand frames anywhere in the unit; the rest is the period's. */
        for (int k = 0; k < count && !error; k++) {
            const Frame *f = &frames[k];
            if (f->id >= DEMAND_BASE && f->id <= DEMAND_BASE + 4) {
                if (f->dlc != 8) {
                    error = "a demand frame without 8 data bytes";
                    break;
                }
                demand_kind = f->id - DEMAND_BASE; /* the map's kinds are the ABI's */
                demand_value = f64_le(f->data);
            } else if (f->id == PING) {
                ping = 1;
            } else if (f->id == END) {
                end = 1;
            } else {
                sense[senses++] = *f;
            }
        }
        if (error) {
            invalid++;
            fprintf(stderr, "hil_ecu: period frames ignored: %s\n", error);
            continue;
        }
        if (ping) {
            Frame pong = {PONG, 0, {0}};
            send_frames(fd, &pong, 1, &from);
            continue;
        }
        if (end) {
            ended = 1;
            break;
        }
        if (senses == 0) continue;
        AntislipCarInputF64 in;
        if (antislip_car_f64_input_default(&in) != ANTISLIP_STATUS_OK)
            fail("input_default", antislip_last_error_message());
        in.demand_kind = demand_kind;
        in.demand_value = demand_value;
        uint32_t seq = 0;
        error = decode_sense(sense, senses, axles, &in, &seq);
        if (error) {
            invalid++;
            fprintf(stderr, "hil_ecu: period frames ignored: %s\n", error);
            continue;
        }
        AntislipCarOutputF64 out;
        if (antislip_car_f64_update(car, &in, &out) != ANTISLIP_STATUS_OK)
            fail("update", antislip_last_error_message());
        periods++;
        encode_reply(car, axles, seq, &out, &reply);
        send_frames(fd, reply.frames, reply.count, &from);
    }
    fprintf(stderr, "hil_ecu: %lu control periods, %lu invalid datagrams, %s\n", periods, invalid,
            ended ? "ended by the bench" : "idle timeout");
    antislip_car_f64_free(car);
    return ended ? 0 : 1;
}
