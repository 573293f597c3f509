/*---------------------------------------------------------------------------*\
Class
    Foam::GTAB

Description
    The G-TAB breakup model of cohesive aggregates (Yao & Capecelatro, JFM 911
    A10, 2021) as a spray BreakupModel: the granular Taylor-analogy oscillator
    (4.7)-(4.14) and the breakup rate (4.15), advanced exactly over each step
    by gtab_parcel_advance.

    Parcel slots (all written, read on restart and moved across processors
    with the parcel, as OpenFOAM's own fields):
        y, yDot   the distortion y (4.7) and dy/dt
        tc        before breakup the G-TAB age (s: the time spent in known
                  turbulence), from breakup on -1 - the age at breakup
        d0        the release diameter D0 (set at injection)
        ms, KHindex  the carrier's k and epsilon in the parcel's cell at the
                  start of the step, set by the GTABCarrier cloud function
                  (required with this model; a parcel without them, e.g. in
                  the step of its injection, is not advanced)
    N_c = N_0 (d/D0)^3, N_0 from `particles` if given, else phi (D0/d_p)^3:
    use it with atomizationModel none and no phase change, which would use
    the same slots or change d. The fluid density and viscosity are the
    dictionary's, as for gtabFields.

    Breakup rule (mass conserving, no child parcel): when the model releases
    primaries (N_c falls to N'), d' = D0 (N'/N_0)^(1/3) and
    nParticle' = nParticle (d/d')^3; at N_c = 1 the parcel carries primaries
    of d_p.

    Trace (for checking, off by default): `traceParcels N;` in GTABCoeffs
    writes every call of the model for the first N parcels it meets to
    postProcessing/gtabBreakup/trace.dat (in each processor's directory), one
    line per call: the parcel's trace number, the time, what the model
    receives (dt, k, epsilon, d0) and the parcel's d, tc, nParticle, y, yDot
    before and after, whether the library advanced it, and the step's
    broke_in_step and released. The model does not see the parcel, so a
    parcel is known by where its slots are in memory (stable while it lives on
    one processor) together with its d0. Replaying the lines through the
    library must give the same states (adapters/openfoam/check_spray.py).

Usage (sprayCloudProperties, subModels)
    breakupModel    GTAB;
    GTABCoeffs
    {
        particle_diameter 20e-6; particle_density 2650; hamaker 8e-19;
        solid_fraction 0.6; fluid_density 1.2; kinematic_viscosity 1.5e-5;
        c_k 2e-4;            // coefficients: the library's defaults
        traceParcels 0;      // optional: trace the first N parcels
    }
    cloudFunctions { gtabCarrier1 { type GTABCarrier; } }
\*---------------------------------------------------------------------------*/

#ifndef GTABBreakupModel_H
#define GTABBreakupModel_H

#include "BreakupModel.H"
#include "gtab.h"

#include <fstream>
#include <map>
#include <memory>
#include <utility>

namespace Foam
{

template<class CloudType>
class GTAB
:
    public BreakupModel<CloudType>
{
    GtabCase base_;
    GtabCoefficients coefficients_;

    //- The trace of the first parcels met (shared by the copies of the model)
    struct Trace
    {
        label maxParcels;
        label nParcels;
        //- Slot address of a traced parcel -> (its trace number, its d0)
        std::map<const scalar*, std::pair<label, scalar>> parcels;
        std::ofstream os;
    };
    std::shared_ptr<Trace> trace_;

    //- The trace number of the parcel whose d slot is at d, or -1
    label traced(const scalar& d, const scalar d0);

    //- Advances one parcel's slots over dt; false where the library was not
    //  called or failed (no carrier values yet, outside the model's range)
    bool advance
    (
        const scalar dt,
        scalar& d,
        scalar& tc,
        const scalar ms,
        scalar& nParticle,
        const scalar KHindex,
        scalar& y,
        scalar& yDot,
        const scalar d0,
        GtabParcelStep* step
    );

public:

    TypeName("GTAB");

    GTAB(const dictionary& dict, CloudType& owner);

    GTAB(const GTAB<CloudType>& bum);

    virtual autoPtr<BreakupModel<CloudType>> clone() const
    {
        return autoPtr<BreakupModel<CloudType>>(new GTAB<CloudType>(*this));
    }

    virtual ~GTAB() = default;

    virtual bool update
    (
        const scalar dt,
        const vector& g,
        scalar& d,
        scalar& tc,
        scalar& ms,
        scalar& nParticle,
        scalar& KHindex,
        scalar& y,
        scalar& yDot,
        const scalar d0,
        const scalar rho,
        const scalar mu,
        const scalar sigma,
        const vector& U,
        const scalar rhoc,
        const scalar muc,
        const vector& Urel,
        const scalar Urmag,
        const scalar tMom,
        scalar& dChild,
        scalar& massChild
    );
};

} // End namespace Foam

#ifdef NoRepository
    #include "GTAB.C"
#endif

#endif
