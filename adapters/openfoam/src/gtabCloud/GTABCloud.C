#include "GTABCloud.H"
#include "gtabMaterial.H"
#include "gtabCarrierFields.H"
#include "IOField.H"
#include "Pstream.H"

#include <cmath>

template<class CloudType>
const char* const Foam::GTABCloud<CloudType>::fieldNames_[7] =
{
    "gtab_y", "gtab_dydt", "gtab_age", "gtab_nc", "gtab_breakupAge", "gtab_broken", "gtab_D0"
};

template<class CloudType>
Foam::GTABCloud<CloudType>::GTABCloud
(
    const dictionary& dict,
    CloudType& owner,
    const word& modelName
)
:
    CloudFunctionObject<CloudType>(dict, owner, modelName, typeName),
    kName_(this->coeffDict().template lookupOrDefault<word>("k", "k")),
    epsilonName_(this->coeffDict().template lookupOrDefault<word>("epsilon", "epsilon")),
    base_(),
    coefficients_(),
    states_(),
    restart_(),
    restartMapped_(false)
{
    dictionary material(this->coeffDict());
    // The aggregate diameter is each parcel's; a nominal one checks the rest.
    if (!material.found("aggregate_diameter"))
    {
        material.add("aggregate_diameter", 20*material.get<scalar>("particle_diameter"));
    }
    base_ = gtabAdapter::readCase(material);
    coefficients_ = gtabAdapter::readCoefficients(this->coeffDict());
    gtabAdapter::validate(base_, coefficients_, this->coeffDict());
    readRestart();
}

template<class CloudType>
Foam::GTABCloud<CloudType>::GTABCloud(const GTABCloud<CloudType>& gc)
:
    CloudFunctionObject<CloudType>(gc),
    kName_(gc.kName_),
    epsilonName_(gc.epsilonName_),
    base_(gc.base_),
    coefficients_(gc.coefficients_),
    states_(gc.states_),
    restart_(gc.restart_),
    restartMapped_(gc.restartMapped_)
{}

template<class CloudType>
typename Foam::GTABCloud<CloudType>::State
Foam::GTABCloud<CloudType>::release(const parcelType& p, const scalar dt) const
{
    GtabCase c = base_;
    c.aggregate_diameter = p.d();
    c.turbulence_kind = GTAB_TURBULENCE_K_EPSILON;
    c.turbulence_a = 1;
    c.turbulence_b = 1;
    GtabParcel g;
    gtabAdapter::check(gtab_parcel_init(&c, &g), "gtab_parcel_init");
    State s;
    s[0] = g.y;
    s[1] = g.dydt;
    s[2] = g.age;
    s[3] = g.n_c;
    s[4] = -1;
    s[5] = 0;
    s[6] = p.d();
    // Injected in this time step: released at injection (age 0), also where the
    // parcel moved here from the processor it was injected on within the step.
    // Else (a parcel from before the cloud function was added) at the start of
    // this move.
    const scalar before = p.age() - dt;
    s[7] = before < this->owner().db().time().deltaTValue() ? 0 : before;
    return s;
}

template<class CloudType>
void Foam::GTABCloud<CloudType>::readRestart()
{
    CloudType& cloud = this->owner();
    IOobject probe = cloud.fieldIOobject(fieldNames_[0], IOobject::MUST_READ);
    if (!probe.typeHeaderOk<IOField<scalar>>(true))
    {
        return;
    }
    for (label j = 0; j < 7; ++j)
    {
        const IOField<scalar> f(cloud.fieldIOobject(fieldNames_[j], IOobject::MUST_READ));
        restart_.setSize(f.size());
        forAll(f, i)
        {
            restart_[i][j] = f[i];
        }
    }
    Info<< "    GTABCloud: read the G-TAB state of " << restart_.size()
        << " parcels from " << cloud.time().timeName() << endl;
}

template<class CloudType>
void Foam::GTABCloud<CloudType>::preEvolve()
{
    if (!restartMapped_)
    {
        restartMapped_ = true;
        label i = 0;
        for (const parcelType& p : this->owner())
        {
            if (i < restart_.size())
            {
                State s = restart_[i++];
                s[7] = p.age();  // written at the end of a step: advanced up to it
                states_.set(labelPair(p.origProc(), p.origId()), s);
            }
        }
        restart_.clear();
    }
    CloudFunctionObject<CloudType>::preEvolve();
}

template<class CloudType>
void Foam::GTABCloud<CloudType>::postMove
(
    parcelType& p,
    const scalar dt,
    const point&,
    bool&
)
{
    const labelPair key(p.origProc(), p.origId());
    if (!states_.found(key))
    {
        states_.set(key, release(p, dt));
    }
    State& s = states_[key];
    // Normally the state is one move behind the parcel. A parcel that crossed
    // from another processor within this step was advanced there up to the
    // crossing, but that state arrives only with the merge after the step:
    // the state here is as of the step's start and is advanced over all it is
    // behind (see the class description).
    const scalar behind = p.age() - s[7];
    const scalar interval = mag(behind - dt) <= 1e-9*max(dt, behind) ? dt : behind;
    s[7] = p.age();
    if (interval <= 0)
    {
        return;
    }
    const fvMesh& mesh = this->owner().mesh();
    const label celli = p.cell();
    GtabCase c = base_;
    c.aggregate_diameter = s[6];
    c.turbulence_kind = GTAB_TURBULENCE_K_EPSILON;
    c.turbulence_a = gtabAdapter::carrierField(mesh, kName_)[celli];
    c.turbulence_b = gtabAdapter::carrierField(mesh, epsilonName_)[celli];

    GtabParcel g;
    g.y = s[0];
    g.dydt = s[1];
    g.age = s[2];
    g.n_c = s[3];
    g.breakup_age = s[4] < 0 ? std::nan("") : s[4];
    g.broken = s[5] > 0.5 ? 1 : 0;
    GtabParcelStep step;
    const int status = gtab_parcel_advance(&g, &c, &coefficients_, interval, &step);
    if (status != GTAB_OK)
    {
        // Outside the model's range (e.g. k = 0): the parcel ages, its state is kept.
        s[2] += interval;
        return;
    }
    const scalar nBefore = s[3];
    s[0] = g.y;
    s[1] = g.dydt;
    s[2] = g.age;
    s[3] = g.n_c;
    s[4] = g.broken ? g.breakup_age : -1;
    s[5] = g.broken;
    if (g.n_c < nBefore)
    {
        // N_0 is N_c at release: the state keeps it implicitly through D0.
        GtabParcel fresh;
        GtabCase c0 = c;
        gtabAdapter::check(gtab_parcel_init(&c0, &fresh), "gtab_parcel_init");
        const scalar dNew =
            g.n_c <= 1 ? base_.particle_diameter : s[6]*std::cbrt(g.n_c/fresh.n_c);
        const scalar dOld = p.d();
        if (dNew < dOld)
        {
            p.nParticle() *= pow3(dOld/dNew);
            p.d() = dNew;
        }
    }
}

template<class CloudType>
void Foam::GTABCloud<CloudType>::postEvolve()
{
    if (Pstream::parRun())
    {
        Pstream::mapCombineGather(states_, newerOp());
        Pstream::mapCombineScatter(states_);
    }
    CloudFunctionObject<CloudType>::postEvolve();
}

template<class CloudType>
void Foam::GTABCloud<CloudType>::write()
{
    CloudType& cloud = this->owner();
    const label n = cloud.size();
    for (label j = 0; j < 7; ++j)
    {
        IOField<scalar> f(cloud.fieldIOobject(fieldNames_[j], IOobject::NO_READ), n);
        label i = 0;
        for (const parcelType& p : cloud)
        {
            const labelPair key(p.origProc(), p.origId());
            f[i++] = states_.found(key) ? states_[key][j] : 0;
        }
        f.write(n > 0);
    }
}
