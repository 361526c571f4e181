add_executable(multi_rate_error main.cpp)
target_link_libraries(multi_rate_error PRIVATE peendem::peendem peendem_project_options)
peendem_add_bench(multi_rate_error 2000 2)
