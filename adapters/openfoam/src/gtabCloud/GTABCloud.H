/*---------------------------------------------------------------------------*\
Class
    Foam::GTABCloud

Description
    A cloud function object that carries the G-TAB state of aggregate parcels
    (Yao & Capecelatro, JFM 911 A10, 2021): after each parcel's move over dt it
    advances the parcel's oscillator and fragmentation with gtab_parcel_advance
    in the carrier's k and epsilon of the parcel's cell (exact over the step,
    the turbulence frozen over it), and applies the breakup rule below.

    State: per parcel (keyed by origProc, origId) y, dy/dt, age, N_c, breakup
    age, broken and the release diameter D0, and the parcel's own age up to
    which the state was advanced. At write times it is written as parcel
    fields gtab_y, gtab_dydt, gtab_age, gtab_nc, gtab_breakupAge, gtab_broken,
    gtab_D0 in the cloud's lagrangian directory and read back on restart (in
    the cloud's parcel order, so decomposePar and reconstructPar carry them
    like OpenFOAM's own parcel fields).

    Across processors: after each time step the states are merged over the
    processors, the one advanced furthest (by the parcel's age) winning, so a
    parcel that moved to another processor finds its state there at the next
    step (an all-to-all exchange of every state: meant for modest parcel
    counts). A parcel that crosses to another processor within a step brings
    no state with it; there its state is as of the step's start and is
    advanced over all it is behind the parcel (the part of the step spent on
    the other processor included) in the carrier of its new cell: exact in
    uniform turbulence, otherwise that part of the step sees the new cell's
    k and epsilon.

    Breakup rule (mass conserving): each parcel stands for nParticle aggregates
    of N_c primary particles. When the model releases primaries (N_c falls
    from N to N'), the parcel's mass is kept and shared among the fragments:
    d' = D0 (N'/N_0)^(1/3), nParticle' = nParticle (d/d')^3. A parcel the
    model finds fully fragmented (N_c = 1) carries primaries of d_p.

    k and epsilon are the solver's fields, or, for a carrier without them
    (laminar, LES), fields of those names read once from the start time.

    A parcel's first sighting releases it: D0 = its diameter, N_0 from
    `particles` if given, else phi (D0/d_p)^3; the state starts at the
    parcel's injection when it was injected in this time step, else at the
    start of the move (a parcel from before the cloud function was added).
    A parcel injected on one processor that broke and crossed to another
    within its first step is released there again with its new diameter.

Usage (cloudProperties, cloudFunctions)
    gtab1
    {
        type                GTABCloud;
        k                   k;            // carrier field names
        epsilon             epsilon;
        particle_diameter   20e-6;  particle_density 2650;  hamaker 8e-19;
        solid_fraction      0.6;
        fluid_density       1.2;    kinematic_viscosity 1.5e-5;
        GTABCoeffs          { }         // optional: the library's defaults
    }
    (aggregate_diameter is the parcel's; the other keys as in gtabMaterial.H.)
\*---------------------------------------------------------------------------*/

#ifndef GTABCloud_H
#define GTABCloud_H

#include "CloudFunctionObject.H"
#include "FixedList.H"
#include "labelPairHashes.H"
#include "volFields.H"
#include "gtab.h"

namespace Foam
{

template<class CloudType>
class GTABCloud
:
    public CloudFunctionObject<CloudType>
{
public:

    typedef typename CloudType::parcelType parcelType;

    //- y, dydt, age, n_c, breakupAge (-1 before), broken (0/1), D0 and the
    //  parcel's age up to which the state was advanced (not written: on
    //  restart the parcel's age)
    typedef FixedList<scalar, 8> State;

    //- Of two copies of a state, the one advanced furthest
    struct newerOp
    {
        void operator()(State& x, const State& y) const
        {
            if (y[7] > x[7])
            {
                x = y;
            }
        }
    };

private:

    word kName_;
    word epsilonName_;
    GtabCase base_;
    GtabCoefficients coefficients_;
    LabelPairMap<State> states_;

    //- The states read at the start time, in the cloud's parcel order,
    //  given to the parcels at the first step
    List<State> restart_;
    bool restartMapped_;

    static const char* const fieldNames_[7];

    //- The state of a parcel first seen at the end of a move over dt
    State release(const parcelType& p, const scalar dt) const;

    //- Reads the states written at the start time (at construction, before
    //  the solver's time advances)
    void readRestart();

protected:

    virtual void write();

public:

    TypeName("GTABCloud");

    GTABCloud(const dictionary& dict, CloudType& owner, const word& modelName);

    GTABCloud(const GTABCloud<CloudType>& gc);

    virtual autoPtr<CloudFunctionObject<CloudType>> clone() const
    {
        return autoPtr<CloudFunctionObject<CloudType>>
        (
            new GTABCloud<CloudType>(*this)
        );
    }

    virtual ~GTABCloud() = default;

    const LabelPairMap<State>& states() const { return states_; }

    virtual void preEvolve();

    virtual void postEvolve();

    virtual void postMove
    (
        parcelType& p,
        const scalar dt,
        const point& position0,
        bool& keepParticle
    );
};

} // End namespace Foam

#ifdef NoRepository
    #include "GTABCloud.C"
#endif

#endif
