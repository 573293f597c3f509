/*---------------------------------------------------------------------------*\
    gtabMaterial.H: the G-TAB case and coefficients of an OpenFOAM dictionary.

    The material keywords are the C library's GtabCase field names (SI units);
    the GTABCoeffs sub-dictionary holds the coefficients, each defaulting to the
    library's (gtab_coefficients_default: the paper's values).

        particle_diameter   20e-6;    // d_p (m)
        particle_density    2650;     // rho_p (kg/m^3)
        hamaker             8e-19;    // A (J)
        restitution         0.9;      // e (optional, 0.9)
        youngs_modulus      0;        // Pa (optional, 0 = unknown)
        aggregate_diameter  400e-6;   // D (m)
        solid_fraction      0.6;      // phi (optional, 0 = from particles, else 0.6)
        max_solid_fraction  0;        // phi_c (optional, 0 = 0.64)
        particles           5484;     // N_p (optional, 0 = from phi)
        fluid_density       1.2;      // rho (kg/m^3)
        kinematic_viscosity 1.5e-5;   // nu (m^2/s)
        GTABCoeffs { c_f 0.8; c_k 2e-4; c_d 0.3; c_b 1; c_theta 0.2;
                     rate_constant 28; ad_eta_crit 1.8; ad_eta_instant 0.5; }
\*---------------------------------------------------------------------------*/

#ifndef gtabMaterial_H
#define gtabMaterial_H

#include "dictionary.H"
#include "error.H"
#include "gtab.h"

namespace Foam
{
namespace gtabAdapter
{

//- Throws a FatalError naming the call and the library's message for a non-zero status.
inline void check(int status, const char* call)
{
    if (status != GTAB_OK)
    {
        char msg[1024] = {0};
        gtab_last_error(msg, sizeof msg);
        FatalErrorInFunction
            << call << ": " << gtab_error_message(status) << ": " << msg
            << exit(FatalError);
    }
}

//- The material, aggregate and fluid of dict (turbulence left for the caller).
inline GtabCase readCase(const dictionary& dict)
{
    GtabCase c{};
    c.particle_diameter = dict.get<scalar>("particle_diameter");
    c.particle_density = dict.get<scalar>("particle_density");
    c.hamaker = dict.get<scalar>("hamaker");
    c.restitution = dict.lookupOrDefault<scalar>("restitution", 0.9);
    c.youngs_modulus = dict.lookupOrDefault<scalar>("youngs_modulus", 0);
    c.aggregate_diameter = dict.get<scalar>("aggregate_diameter");
    c.solid_fraction = dict.lookupOrDefault<scalar>("solid_fraction", 0);
    c.max_solid_fraction = dict.lookupOrDefault<scalar>("max_solid_fraction", 0);
    c.particles = dict.lookupOrDefault<scalar>("particles", 0);
    c.fluid_density = dict.get<scalar>("fluid_density");
    c.kinematic_viscosity = dict.get<scalar>("kinematic_viscosity");
    c.turbulence_kind = GTAB_TURBULENCE_K_EPSILON;
    return c;
}

//- The coefficients of dict's optional GTABCoeffs, over the library's defaults.
inline GtabCoefficients readCoefficients(const dictionary& dict)
{
    GtabCoefficients k{};
    check(gtab_coefficients_default(&k), "gtab_coefficients_default");
    const dictionary d = dict.subOrEmptyDict("GTABCoeffs");
    d.readIfPresent("c_f", k.c_f);
    d.readIfPresent("c_k", k.c_k);
    d.readIfPresent("c_d", k.c_d);
    d.readIfPresent("c_b", k.c_b);
    d.readIfPresent("c_theta", k.c_theta);
    d.readIfPresent("rate_constant", k.rate_constant);
    d.readIfPresent("ad_eta_crit", k.ad_eta_crit);
    d.readIfPresent("ad_eta_instant", k.ad_eta_instant);
    return k;
}

//- Fails with the library's message (naming the key) when the material or the
//  coefficients are out of range, checked once on a nominal turbulence.
inline void validate(GtabCase c, const GtabCoefficients& k, const dictionary& dict)
{
    c.turbulence_kind = GTAB_TURBULENCE_K_EPSILON;
    c.turbulence_a = 1;
    c.turbulence_b = 1;
    GtabPrediction p;
    const int s = gtab_predict(&c, &k, &p);
    if (s != GTAB_OK)
    {
        char msg[1024] = {0};
        gtab_last_error(msg, sizeof msg);
        FatalIOErrorInFunction(dict)
            << "G-TAB material or GTABCoeffs out of range: " << msg
            << exit(FatalIOError);
    }
}

//- Sets the library's batch threads from dict's `threads` (default 1: the host's
//  ranks or threads already use the cores; 0 = the library's default).
inline void readThreads(const dictionary& dict)
{
    check(gtab_set_threads(dict.lookupOrDefault<label>("threads", 1)), "gtab_set_threads");
}

} // End namespace gtabAdapter
} // End namespace Foam

#endif
