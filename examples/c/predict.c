/* A host program that links libgtab.a and predicts breakup for the paper's Re_lambda = 64,
 * D = 20 d_p aggregate with A = 8e-19 J, then marches a parcel through the same conditions.
 * Build: cc -I include examples/c/predict.c target/release/libgtab.a -lpthread -ldl -lm -o predict
 * or, with the library installed by capi/install.sh: cc examples/c/predict.c $(pkg-config --cflags --libs gtab),
 * or with CMake: examples/c/CMakeLists.txt (find_package(gtab)). */
#include <math.h>
#include <stdio.h>
#include "gtab.h"

int main(void) {
    GtabCase c = {0};
    c.particle_diameter = 20e-6;
    c.particle_density = 2650.0;
    c.hamaker = 8e-19;
    c.restitution = 0.9;
    c.aggregate_diameter = 400e-6;
    c.solid_fraction = 0.6;
    c.particles = 5484.0;
    c.fluid_density = 1.2;
    c.kinematic_viscosity = 1.5e-5;
    c.turbulence_kind = GTAB_TURBULENCE_RE_LAMBDA_ETA;
    c.turbulence_a = 64.0;
    c.turbulence_b = 20e-6 / 0.80;

    GtabCoefficients coef;
    if (gtab_coefficients_default(&coef) != GTAB_OK) return 1;

    GtabPrediction p;
    int s = gtab_predict(&c, &coef, &p);
    if (s != GTAB_OK) {
        char msg[256];
        gtab_last_error(msg, sizeof msg);
        fprintf(stderr, "gtab_predict: %s: %s\n", gtab_error_message(s), msg);
        return 1;
    }
    printf("gtab %s\n", gtab_version());
    printf("regime %d\n", p.regime);
    printf("t_br %.17g\n", p.t_br);
    printf("ad_eta %.17g\n", p.ad_eta);
    printf("breakup_rate %.17g\n", p.breakup_rate);

    /* March a parcel with a host step of t_br/7: it must break at t_br. */
    GtabParcel parcel;
    gtab_parcel_init(&c, &parcel);
    GtabParcelStep st;
    for (int i = 0; i < 100 && !parcel.broken; i++)
        if (gtab_parcel_advance(&parcel, &c, &coef, p.t_br / 7.0, &st) != GTAB_OK) return 1;
    printf("parcel_breakup_age %.17g\n", parcel.breakup_age);

    /* Errors come back as codes with a message naming the field. */
    GtabCase bad = c;
    bad.particle_diameter = -1.0;
    s = gtab_predict(&bad, NULL, &p);
    char msg[256];
    gtab_last_error(msg, sizeof msg);
    printf("bad_input %d %s\n", s, msg);
    if (gtab_predict(NULL, NULL, &p) != GTAB_ERR_NULL) return 1;

    /* Batch. */
    GtabCase cells[3] = {c, c, c};
    cells[1].turbulence_a = 43.0;
    cells[2].hamaker = 1e-21;
    GtabPrediction out[3];
    int status[3];
    if (gtab_predict_batch(cells, 3, NULL, out, status) != GTAB_OK) return 1;
    printf("batch_regimes %d %d %d\n", out[0].regime, out[1].regime, out[2].regime);

    /* A host that runs one MPI rank per core keeps the batch call on its own thread. */
    if (gtab_set_threads(1) != GTAB_OK) return 1;
    GtabPrediction serial[3];
    if (gtab_predict_batch(cells, 3, NULL, serial, NULL) != GTAB_OK) return 1;
    for (int i = 0; i < 3; i++)
        if (serial[i].t_br != out[i].t_br && !(isinf(serial[i].t_br) && isinf(out[i].t_br))) return 1;
    printf("threads %d\n", gtab_threads());
    if (gtab_set_threads(-1) != GTAB_ERR_INVALID) return 1;
    return 0;
}
