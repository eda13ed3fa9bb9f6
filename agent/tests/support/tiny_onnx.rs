//! Tiny ONNX models built by hand-encoding their protobuf, for the `onnx` perception's tests
//! (included by `agent/tests/perception_onnx.rs` and `bench/tests/segmentation.rs`).

#![allow(
    dead_code,
    reason = "shared by several test binaries, each using a part"
)]

// A minimal protobuf writer and the ONNX messages the models need (field numbers from onnx.proto).

pub fn varint(out: &mut Vec<u8>, mut v: u64) {
    while v >= 0x80 {
        out.push(v as u8 | 0x80);
        v >>= 7;
    }
    out.push(v as u8);
}

/// A message under construction: fields appended in order.
#[derive(Default)]
pub struct Msg(Vec<u8>);

impl Msg {
    fn int(mut self, field: u32, v: i64) -> Msg {
        varint(&mut self.0, (field as u64) << 3);
        varint(&mut self.0, v as u64);
        self
    }
    fn bytes(mut self, field: u32, b: &[u8]) -> Msg {
        varint(&mut self.0, (field as u64) << 3 | 2);
        varint(&mut self.0, b.len() as u64);
        self.0.extend_from_slice(b);
        self
    }
    fn str(self, field: u32, s: &str) -> Msg {
        self.bytes(field, s.as_bytes())
    }
    fn msg(self, field: u32, m: Msg) -> Msg {
        self.bytes(field, &m.0)
    }
}

pub const FLOAT: i64 = 1;
pub const INT64: i64 = 7;

/// TensorProto: dims 1, data_type 2, name 8, raw_data 9 (little-endian).
pub fn tensor(name: &str, data_type: i64, dims: &[i64], raw: &[u8]) -> Msg {
    let mut m = Msg::default();
    for &d in dims {
        m = m.int(1, d);
    }
    m.int(2, data_type).str(8, name).bytes(9, raw)
}

pub fn i64s(v: &[i64]) -> Vec<u8> {
    v.iter().flat_map(|x| x.to_le_bytes()).collect()
}

pub fn f32s(v: &[f32]) -> Vec<u8> {
    v.iter().flat_map(|x| x.to_le_bytes()).collect()
}

/// ValueInfoProto { name 1, type 2: TypeProto { tensor_type 1: { elem_type 1, shape 2 } } };
/// dims are numbers or symbolic names.
pub fn value_info(name: &str, elem_type: i64, dims: &[&str]) -> Msg {
    let mut shape = Msg::default();
    for d in dims {
        let dim = match d.parse::<i64>() {
            Ok(v) => Msg::default().int(1, v),
            Err(_) => Msg::default().str(2, d),
        };
        shape = shape.msg(1, dim);
    }
    let tensor_type = Msg::default().int(1, elem_type).msg(2, shape);
    Msg::default()
        .str(1, name)
        .msg(2, Msg::default().msg(1, tensor_type))
}

/// NodeProto: input 1, output 2, op_type 4, attribute 5.
pub fn node(op: &str, inputs: &[&str], outputs: &[&str], attributes: Vec<Msg>) -> Msg {
    let mut m = Msg::default();
    for i in inputs {
        m = m.str(1, i);
    }
    for o in outputs {
        m = m.str(2, o);
    }
    m = m.str(4, op);
    for a in attributes {
        m = m.msg(5, a);
    }
    m
}

/// AttributeProto: name 1, i 3, t 5, type 20 (INT = 2, TENSOR = 4).
pub fn attr_int(name: &str, v: i64) -> Msg {
    Msg::default().str(1, name).int(3, v).int(20, 2)
}

pub fn attr_tensor(name: &str, t: Msg) -> Msg {
    Msg::default().str(1, name).msg(5, t).int(20, 4)
}

/// A graph's start: `out` = Cast(Greater(red channel of `image`, 0.5)) as float, with the
/// initializers it needs and the input `image [1, 3, H, W]` (protobuf reads repeated fields in
/// any order, so the rest of the graph can follow).
fn red_mask(out: &str) -> Msg {
    Msg::default()
        .msg(
            1,
            node(
                "Slice",
                &["image", "starts", "ends", "axes"],
                &["red"],
                vec![],
            ),
        )
        .msg(1, node("Greater", &["red", "half"], &["lit"], vec![]))
        .msg(
            1,
            node("Cast", &["lit"], &[out], vec![attr_int("to", FLOAT)]),
        )
        .msg(5, tensor("starts", INT64, &[1], &i64s(&[0])))
        .msg(5, tensor("ends", INT64, &[1], &i64s(&[1])))
        .msg(5, tensor("axes", INT64, &[1], &i64s(&[1])))
        .msg(5, tensor("half", FLOAT, &[], &f32s(&[0.5])))
        .msg(11, value_info("image", FLOAT, &["1", "3", "H", "W"]))
}

/// ModelProto: ir_version 1, producer_name 2, graph 7, opset_import 8 { domain 1, version 2 }.
fn model(graph: Msg) -> Vec<u8> {
    Msg::default()
        .int(1, 8)
        .str(2, "ieve-tests")
        .msg(7, graph)
        .msg(8, Msg::default().str(1, "").int(2, 17))
        .0
}

/// The tiny segmenter: every pixel whose red channel exceeds 0.5 is one detection of each label
/// in `labels`, all scoring 0.9 (`labels` of another length than one disagrees with `scores`).
pub fn tiny_model(labels: &[i64]) -> Vec<u8> {
    let n = labels.len() as i64;
    let graph = red_mask("masks")
        .msg(
            1,
            node(
                "Constant",
                &[],
                &["labels"],
                vec![attr_tensor("value", tensor("", INT64, &[n], &i64s(labels)))],
            ),
        )
        .msg(
            1,
            node(
                "Constant",
                &[],
                &["scores"],
                vec![attr_tensor("value", tensor("", FLOAT, &[1], &f32s(&[0.9])))],
            ),
        )
        .str(2, "tiny-segmenter")
        .msg(12, value_info("labels", INT64, &[&n.to_string()]))
        .msg(12, value_info("scores", FLOAT, &["1"]))
        .msg(12, value_info("masks", FLOAT, &["1", "1", "H", "W"]));
    model(graph)
}

/// The tiny semantic segmenter: `probs [1, 2, H, W]`, class 1 at 0.9 wherever the red channel
/// exceeds 0.5 (background 0.1 there), background 1.0 elsewhere.
pub fn tiny_semantic_model() -> Vec<u8> {
    let graph = red_mask("litf")
        .msg(1, node("Mul", &["litf", "nine"], &["chair"], vec![]))
        .msg(1, node("Sub", &["one", "chair"], &["background"], vec![]))
        .msg(
            1,
            node(
                "Concat",
                &["background", "chair"],
                &["probs"],
                vec![attr_int("axis", 1)],
            ),
        )
        .str(2, "tiny-semantic-segmenter")
        .msg(5, tensor("nine", FLOAT, &[], &f32s(&[0.9])))
        .msg(5, tensor("one", FLOAT, &[], &f32s(&[1.0])))
        .msg(12, value_info("probs", FLOAT, &["1", "2", "H", "W"]));
    model(graph)
}
