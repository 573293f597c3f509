/*---------------------------------------------------------------------------*\
Class
    Foam::GTABCarrier

Description
    The carrier's turbulence for the GTAB spray breakup model: before each
    cloud step and after each parcel move it stores the k and epsilon of the
    parcel's cell in the parcel's ms and KHindex slots (free with GTAB, which
    reads them), so that a step's breakup sees the turbulence of the cell the
    parcel starts the step in.

Usage (sprayCloudProperties, cloudFunctions)
    gtabCarrier1 { type GTABCarrier; k k; epsilon epsilon; }
\*---------------------------------------------------------------------------*/

#ifndef GTABCarrier_H
#define GTABCarrier_H

#include "CloudFunctionObject.H"
#include "volFields.H"
#include "gtabCarrierFields.H"

namespace Foam
{

template<class CloudType>
class GTABCarrier
:
    public CloudFunctionObject<CloudType>
{
    word kName_;
    word epsilonName_;

    template<class ParcelType>
    void store(ParcelType& p) const
    {
        const fvMesh& mesh = this->owner().mesh();
        p.ms() = gtabAdapter::carrierField(mesh, kName_)[p.cell()];
        p.KHindex() = gtabAdapter::carrierField(mesh, epsilonName_)[p.cell()];
    }

protected:

    //- Nothing to write: the slots are the parcels' own fields
    virtual void write()
    {}

public:

    typedef typename CloudType::parcelType parcelType;

    TypeName("GTABCarrier");

    GTABCarrier(const dictionary& dict, CloudType& owner, const word& modelName)
    :
        CloudFunctionObject<CloudType>(dict, owner, modelName, typeName),
        kName_(this->coeffDict().template lookupOrDefault<word>("k", "k")),
        epsilonName_(this->coeffDict().template lookupOrDefault<word>("epsilon", "epsilon"))
    {}

    GTABCarrier(const GTABCarrier<CloudType>& gc)
    :
        CloudFunctionObject<CloudType>(gc),
        kName_(gc.kName_),
        epsilonName_(gc.epsilonName_)
    {}

    virtual autoPtr<CloudFunctionObject<CloudType>> clone() const
    {
        return autoPtr<CloudFunctionObject<CloudType>>(new GTABCarrier<CloudType>(*this));
    }

    virtual ~GTABCarrier() = default;

    virtual void preEvolve()
    {
        for (parcelType& p : this->owner())
        {
            store(p);
        }
        CloudFunctionObject<CloudType>::preEvolve();
    }

    virtual void postMove(parcelType& p, const scalar, const point&, bool&)
    {
        store(p);
    }
};

} // End namespace Foam

#endif
