#include "GTAB.H"
#include "gtabMaterial.H"

#include <cmath>

template<class CloudType>
Foam::GTAB<CloudType>::GTAB(const dictionary& dict, CloudType& owner)
:
    BreakupModel<CloudType>(dict, owner, typeName, false),
    base_(),
    coefficients_()
{
    dictionary material(this->coeffDict());
    if (!material.found("aggregate_diameter"))
    {
        material.add("aggregate_diameter", 20*material.get<scalar>("particle_diameter"));
    }
    base_ = gtabAdapter::readCase(material);
    // The coefficients sit in GTABCoeffs beside the material.
    dictionary wrapped;
    wrapped.add("GTABCoeffs", this->coeffDict());
    coefficients_ = gtabAdapter::readCoefficients(wrapped);
    gtabAdapter::validate(base_, coefficients_, this->coeffDict());

    const label n = this->coeffDict().template lookupOrDefault<label>("traceParcels", 0);
    if (n < 0)
    {
        FatalIOErrorInFunction(this->coeffDict())
            << "traceParcels " << n << ": must be >= 0 (0: no trace)"
            << exit(FatalIOError);
    }
    if (n > 0)
    {
        const fileName dir = owner.mesh().time().path()/"postProcessing"/"gtabBreakup";
        mkDir(dir);
        trace_ = std::make_shared<Trace>();
        trace_->maxParcels = n;
        trace_->nParcels = 0;
        trace_->os.open(dir/"trace.dat");
        trace_->os.precision(17);
        trace_->os
            << "# parcel time dt k epsilon d0 d tc nParticle y yDot"
            << " d_after tc_after nParticle_after y_after yDot_after"
            << " advanced broke_in_step released\n";
        Info<< "    GTAB: tracing the first " << n << " parcels to "
            << dir/"trace.dat" << endl;
    }
}

template<class CloudType>
Foam::GTAB<CloudType>::GTAB(const GTAB<CloudType>& bum)
:
    BreakupModel<CloudType>(bum),
    base_(bum.base_),
    coefficients_(bum.coefficients_),
    trace_(bum.trace_)
{}

template<class CloudType>
Foam::label Foam::GTAB<CloudType>::traced(const scalar& d, const scalar d0)
{
    auto it = trace_->parcels.find(&d);
    if (it != trace_->parcels.end())
    {
        if (it->second.second == d0)
        {
            return it->second.first;
        }
        // Another parcel now lives where a traced one did.
        trace_->parcels.erase(it);
    }
    if (trace_->nParcels >= trace_->maxParcels)
    {
        return -1;
    }
    const label i = trace_->nParcels++;
    trace_->parcels[&d] = std::make_pair(i, d0);
    return i;
}

template<class CloudType>
bool Foam::GTAB<CloudType>::update
(
    const scalar dt,
    const vector&,
    scalar& d,
    scalar& tc,
    scalar& ms,
    scalar& nParticle,
    scalar& KHindex,
    scalar& y,
    scalar& yDot,
    const scalar d0,
    const scalar,
    const scalar,
    const scalar,
    const vector&,
    const scalar,
    const scalar,
    const vector&,
    const scalar,
    const scalar,
    scalar&,
    scalar&
)
{
    const label t = trace_ ? traced(d, d0) : -1;
    if (t < 0)
    {
        advance(dt, d, tc, ms, nParticle, KHindex, y, yDot, d0, nullptr);
        return false;
    }
    std::ostream& os = trace_->os;
    os  << t << ' ' << this->owner().db().time().value() << ' ' << dt << ' '
        << ms << ' ' << KHindex << ' ' << d0 << ' '
        << d << ' ' << tc << ' ' << nParticle << ' ' << y << ' ' << yDot;
    GtabParcelStep step{};
    const bool advanced =
        advance(dt, d, tc, ms, nParticle, KHindex, y, yDot, d0, &step);
    os  << ' ' << d << ' ' << tc << ' ' << nParticle << ' ' << y << ' ' << yDot
        << ' ' << (advanced ? 1 : 0) << ' ' << step.broke_in_step << ' '
        << step.released << '\n';
    return false;
}

template<class CloudType>
bool Foam::GTAB<CloudType>::advance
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
    GtabParcelStep* stepOut
)
{
    // ms and KHindex carry k and epsilon (GTABCarrier); unknown before the first.
    if (dt <= 0 || !(ms > 0) || !(KHindex > 0))
    {
        return false;
    }
    GtabCase c = base_;
    c.aggregate_diameter = d0;
    c.turbulence_kind = GTAB_TURBULENCE_K_EPSILON;
    c.turbulence_a = ms;
    c.turbulence_b = KHindex;

    GtabParcel g;
    if (gtab_parcel_init(&c, &g) != GTAB_OK)
    {
        return false;  // outside the model's range: the parcel waits
    }
    const scalar n0 = g.n_c;
    // tc >= 0: the G-TAB age before breakup; tc < 0: broken at age -1 - tc.
    const bool broken = tc < 0;
    g.y = y;
    g.dydt = yDot;
    g.age = broken ? -1 - tc : tc;
    g.n_c = min(n0, n0*pow3(d/d0));
    g.broken = broken ? 1 : 0;
    g.breakup_age = broken ? -1 - tc : std::nan("");
    const scalar nBefore = g.n_c;
    GtabParcelStep step;
    if (gtab_parcel_advance(&g, &c, &coefficients_, dt, &step) != GTAB_OK)
    {
        return false;
    }
    if (stepOut)
    {
        *stepOut = step;
    }
    y = g.y;
    yDot = g.dydt;
    tc = g.broken ? -1 - g.breakup_age : g.age;
    if (g.n_c < nBefore)
    {
        const scalar dNew = g.n_c <= 1 ? base_.particle_diameter : d0*std::cbrt(g.n_c/n0);
        if (dNew < d)
        {
            nParticle *= pow3(d/dNew);
            d = dNew;
        }
    }
    return true;
}
