# Independent references (OpenMesh's modified butterfly). OpenMesh stays private: the public
# header is a pimpl, so users of membrane::reference need no OpenMesh headers. The imported
# OpenMesh targets give their headers as SYSTEM, so their warnings stay out of -Werror builds.
membrane_library(reference
  SOURCES src/openmesh_butterfly.cpp
  PUBLIC_DEPS membrane::geometry
  PRIVATE_DEPS OpenMeshCore OpenMeshTools)
