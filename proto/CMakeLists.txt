# The public gRPC API (package mvhsi.v1): C++ library mvhsi_proto, and Python stubs for clients and tests
# (build/proto/python, target mvhsi_proto_python), generated at build time with protoc and the gRPC plugins.
set(MVHSI_PROTOS devices captures daemon preview scenes protocols)
set(proto_out ${CMAKE_CURRENT_BINARY_DIR})
set(py_out ${CMAKE_CURRENT_BINARY_DIR}/python)
file(MAKE_DIRECTORY ${py_out})
find_program(MVHSI_GRPC_PYTHON_PLUGIN grpc_python_plugin)

# A file may import any other of the API (daemon.proto imports captures and devices): each depends on all.
set(all_protos "")
foreach(name ${MVHSI_PROTOS})
  list(APPEND all_protos ${CMAKE_CURRENT_SOURCE_DIR}/mvhsi/v1/${name}.proto)
endforeach()

set(proto_srcs "")
set(py_files "")
foreach(name ${MVHSI_PROTOS})
  set(src ${CMAKE_CURRENT_SOURCE_DIR}/mvhsi/v1/${name}.proto)
  set(gen ${proto_out}/mvhsi/v1/${name})
  add_custom_command(
    OUTPUT ${gen}.pb.cc ${gen}.pb.h ${gen}.grpc.pb.cc ${gen}.grpc.pb.h
    COMMAND protobuf::protoc --proto_path=${CMAKE_CURRENT_SOURCE_DIR} --cpp_out=${proto_out}
            --grpc_out=${proto_out} --plugin=protoc-gen-grpc=${MVHSI_GRPC_CPP_PLUGIN} ${src}
    DEPENDS ${all_protos}
    COMMENT "protoc (C++) ${name}.proto")
  list(APPEND proto_srcs ${gen}.pb.cc ${gen}.grpc.pb.cc)
  if(MVHSI_GRPC_PYTHON_PLUGIN)
    add_custom_command(
      OUTPUT ${py_out}/mvhsi/v1/${name}_pb2.py ${py_out}/mvhsi/v1/${name}_pb2_grpc.py
      COMMAND protobuf::protoc --proto_path=${CMAKE_CURRENT_SOURCE_DIR} --python_out=${py_out}
              --grpc_python_out=${py_out} --plugin=protoc-gen-grpc_python=${MVHSI_GRPC_PYTHON_PLUGIN} ${src}
      DEPENDS ${all_protos}
      COMMENT "protoc (Python) ${name}.proto")
    list(APPEND py_files ${py_out}/mvhsi/v1/${name}_pb2.py ${py_out}/mvhsi/v1/${name}_pb2_grpc.py)
  endif()
endforeach()

# Standard gRPC protocols mvhsid serves with gRPC's own implementations: Python stubs only (tests, scripts).
# (Under grpc_std/, not grpc/: a Python package named grpc would clash with grpcio itself.)
foreach(rel grpc_std/health grpc_std/reflection)
  if(MVHSI_GRPC_PYTHON_PLUGIN)
    add_custom_command(
      OUTPUT ${py_out}/${rel}_pb2.py ${py_out}/${rel}_pb2_grpc.py
      COMMAND protobuf::protoc --proto_path=${CMAKE_CURRENT_SOURCE_DIR} --python_out=${py_out}
              --grpc_python_out=${py_out} --plugin=protoc-gen-grpc_python=${MVHSI_GRPC_PYTHON_PLUGIN}
              ${CMAKE_CURRENT_SOURCE_DIR}/${rel}.proto
      DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${rel}.proto
      COMMENT "protoc (Python) ${rel}.proto")
    list(APPEND py_files ${py_out}/${rel}_pb2.py ${py_out}/${rel}_pb2_grpc.py)
  endif()
endforeach()

add_library(mvhsi_proto ${proto_srcs})
target_include_directories(mvhsi_proto PUBLIC ${proto_out})
target_link_libraries(mvhsi_proto PUBLIC protobuf::libprotobuf gRPC::grpc++)
# Generated code is not ours to keep -Wpedantic clean.
target_compile_options(mvhsi_proto PRIVATE -w)

if(py_files)
  add_custom_target(mvhsi_proto_python ALL DEPENDS ${py_files})
  set(MVHSI_PROTO_PYTHON_DIR ${py_out} CACHE INTERNAL "generated Python stubs")
endif()
