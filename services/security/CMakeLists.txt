# SPDX-License-Identifier: Apache-2.0
# DDS-Security for a lab: the roles, the signed documents, the PKI (`cfguard security init`)
# and the check of a participant's identity; OpenSSL, no Fast DDS (services/dds uses it).
cfguard_add_library(security
  SOURCES security.cpp
  PRIVATE_DEPS OpenSSL::Crypto)
target_include_directories(security PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
