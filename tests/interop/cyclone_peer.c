// SPDX-License-Identifier: Apache-2.0
// An Eclipse Cyclone DDS peer built from cfguard's own .idl files (idlc, C API), to test that
// another vendor talks to the cfguard services.
//   cyclone_peer pub VEHICLE SECONDS   state at 100 Hz (flying), sweep updates for the first second
//   cyclone_peer sub VEHICLE TIMEOUT   waits for an active fault event and an override for VEHICLE
#include <dds/dds.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fault.h"
#include "override.h"
#include "telemetry.h"

static dds_qos_t* qos(dds_reliability_kind_t r, dds_durability_kind_t d, int32_t depth) {
    dds_qos_t* q = dds_create_qos();
    dds_qset_reliability(q, r, DDS_MSECS(100));
    dds_qset_durability(q, d);
    dds_qset_history(q, DDS_HISTORY_KEEP_LAST, depth);
    dds_data_representation_id_t xcdr1[] = {DDS_DATA_REPRESENTATION_XCDR1};
    dds_qset_data_representation(q, 1, xcdr1);
    return q;
}

static int check(dds_entity_t e, const char* what) {
    if (e < 0) {
        fprintf(stderr, "cyclone_peer: %s: %s\n", what, dds_strretcode(-e));
        exit(1);
    }
    return 0;
}

static int publish(dds_entity_t pp, const char* vehicle, double seconds) {
    dds_entity_t st =
        dds_create_topic(pp, &cfguard_msg_State_desc, "cfguard/telemetry/state", NULL, NULL);
    dds_entity_t it = dds_create_topic(pp, &cfguard_msg_InnovationBatch_desc,
                                       "cfguard/telemetry/innovation", NULL, NULL);
    check(st, "state topic");
    check(it, "innovation topic");
    dds_qos_t* sq = qos(DDS_RELIABILITY_BEST_EFFORT, DDS_DURABILITY_VOLATILE, 1);
    dds_qos_t* iq = qos(DDS_RELIABILITY_RELIABLE, DDS_DURABILITY_VOLATILE, 32);
    dds_entity_t sw = dds_create_writer(pp, st, sq, NULL);
    dds_entity_t iw = dds_create_writer(pp, it, iq, NULL);
    check(sw, "state writer");
    check(iw, "innovation writer");
    dds_delete_qos(sq);
    dds_delete_qos(iq);
    dds_sleepfor(DDS_MSECS(1500));  // discovery
    const int steps = (int)(seconds * 100.0);
    for (int k = 0; k < steps; ++k) {
        const int64_t t_us = (int64_t)k * 10000;
        cfguard_msg_State s;
        memset(&s, 0, sizeof s);
        strncpy(s.vehicle, vehicle, sizeof s.vehicle - 1);
        s.t_us = t_us;
        s.pos_m[2] = 1.0f;
        s.flying = true;
        s.supervisor_bits = 16;
        if (dds_write(sw, &s) < 0) {
            fprintf(stderr, "cyclone_peer: state write failed\n");
        }
        if (k % 2 == 0 && t_us <= 1000000) {  // 50 Hz of sweep updates, then an outage
            cfguard_msg_Innovation u;
            memset(&u, 0, sizeof u);
            u.t_us = t_us;
            u.channel = cfguard_msg_CHANNEL_SWEEP;
            u.accepted = true;
            u.nis = 1.0f;
            cfguard_msg_InnovationBatch b;
            memset(&b, 0, sizeof b);
            strncpy(b.vehicle, vehicle, sizeof b.vehicle - 1);
            b.updates._maximum = 1;
            b.updates._length = 1;
            b.updates._buffer = &u;
            b.updates._release = false;
            if (dds_write(iw, &b) < 0) {
                fprintf(stderr, "cyclone_peer: innovation write failed\n");
            }
        }
        dds_sleepfor(DDS_MSECS(10));
    }
    printf("published %d states for %s\n", steps, vehicle);
    return 0;
}

static int subscribe(dds_entity_t pp, const char* vehicle, double timeout_s) {
    dds_entity_t ft =
        dds_create_topic(pp, &cfguard_msg_FaultEvent_desc, "cfguard/fault/event", NULL, NULL);
    dds_entity_t ot = dds_create_topic(pp, &cfguard_msg_OverrideCommand_desc,
                                       "cfguard/override/command", NULL, NULL);
    check(ft, "fault topic");
    check(ot, "override topic");
    dds_qos_t* fq = qos(DDS_RELIABILITY_RELIABLE, DDS_DURABILITY_TRANSIENT_LOCAL, 64);
    dds_qos_t* oq = qos(DDS_RELIABILITY_RELIABLE, DDS_DURABILITY_TRANSIENT_LOCAL, 8);
    dds_entity_t fr = dds_create_reader(pp, ft, fq, NULL);
    dds_entity_t orr = dds_create_reader(pp, ot, oq, NULL);
    check(fr, "fault reader");
    check(orr, "override reader");
    dds_delete_qos(fq);
    dds_delete_qos(oq);
    int fault = 0;
    int command = 0;
    const dds_time_t end = dds_time() + (dds_time_t)(timeout_s * 1e9);
    while (dds_time() < end && !(fault && command)) {
        cfguard_msg_FaultEvent f;
        void* fp[1] = {&f};
        dds_sample_info_t info;
        while (dds_take(fr, fp, &info, 1, 1) > 0) {
            if (info.valid_data && strcmp(f.vehicle, vehicle) == 0) {
                printf("fault %s %s %s %s (statistic %.3g, threshold %.3g)\n", f.vehicle, f.kind,
                       f.detector, f.active ? "active" : "cleared", f.statistic, f.threshold);
                fault = fault || f.active;
            }
        }
        cfguard_msg_OverrideCommand c;
        void* cp[1] = {&c};
        while (dds_take(orr, cp, &info, 1, 1) > 0) {
            if (info.valid_data && strcmp(c.vehicle, vehicle) == 0) {
                printf("override %s action %d reason %s phase %s seq %u\n", c.vehicle,
                       (int)c.action, c.reason, c.phase, c.seq);
                command = command || c.action >= cfguard_msg_ACTION_LEVELOUT;
            }
        }
        dds_sleepfor(DDS_MSECS(20));
    }
    fflush(stdout);
    return fault && command ? 0 : 1;
}

int main(int argc, char** argv) {
    if (argc != 4 || (strcmp(argv[1], "pub") != 0 && strcmp(argv[1], "sub") != 0)) {
        fprintf(stderr, "usage: cyclone_peer pub|sub VEHICLE SECONDS\n");
        return 2;
    }
    const char* d = getenv("CFGUARD_DOMAIN");
    const dds_domainid_t domain = d != NULL ? (dds_domainid_t)atoi(d) : 0;
    dds_entity_t pp = dds_create_participant(domain, NULL, NULL);
    check(pp, "participant");
    const int rc = strcmp(argv[1], "pub") == 0 ? publish(pp, argv[2], atof(argv[3]))
                                               : subscribe(pp, argv[2], atof(argv[3]));
    dds_delete(pp);
    return rc;
}
