# Independent references: OpenMesh's modified butterfly (the subdivision bench's peer and the
# geometry tests' oracle). OpenMesh stays private: the public header is a pimpl, so users of
# membrane::openmesh_reference need no OpenMesh headers. The imported OpenMesh targets give
# their headers as SYSTEM, so their warnings stay out of -Werror builds.
find_package(OpenMesh REQUIRED)

membrane_library(openmesh_reference
  SOURCES src/openmesh_butterfly.cpp
  PUBLIC_DEPS membrane::geometry
  PRIVATE_DEPS OpenMeshCore OpenMeshTools)
