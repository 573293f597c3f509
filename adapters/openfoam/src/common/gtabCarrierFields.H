/*---------------------------------------------------------------------------*\
    gtabCarrierFields.H: the carrier's k or epsilon for the G-TAB cloud models.

    The solver's field when it has one (a RANS turbulence model registers k
    and epsilon); otherwise the field is read once from the current time
    directory holding it (the latest at or before the current time, usually
    the start time) and kept: a prescribed turbulence for laminar or LES
    carriers.
\*---------------------------------------------------------------------------*/

#ifndef gtabCarrierFields_H
#define gtabCarrierFields_H

#include "fvMesh.H"
#include "volFields.H"

namespace Foam
{
namespace gtabAdapter
{

inline const volScalarField& carrierField(const fvMesh& mesh, const word& name)
{
    if (!mesh.foundObject<volScalarField>(name))
    {
        const word instance = mesh.time().findInstance(mesh.dbDir(), name);
        Info<< "    G-TAB: the solver has no field " << name << ": reading it from "
            << instance << " as a prescribed field" << endl;
        regIOobject::store
        (
            new volScalarField
            (
                IOobject
                (
                    name,
                    instance,
                    mesh,
                    IOobject::MUST_READ,
                    IOobject::NO_WRITE
                ),
                mesh
            )
        );
    }
    return mesh.lookupObject<volScalarField>(name);
}

} // End namespace gtabAdapter
} // End namespace Foam

#endif
