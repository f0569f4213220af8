# SPDX-License-Identifier: Apache-2.0
add_subdirectory(crtp)
add_subdirectory(link)
add_subdirectory(session)
add_subdirectory(sim)
