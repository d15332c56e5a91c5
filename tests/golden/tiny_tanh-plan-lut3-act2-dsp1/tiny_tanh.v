// golden case tiny_tanh-plan-lut3-act2-dsp1
// Model tiny_tanh (hash 33db28c2186c470f), target xc7z020clg400-1, scheduled for 200 MHz.
// LATENCY = 10 cycles, II = 3 cycle(s): a vector taken at cycle t (in_valid && in_ready)
// appears at t + LATENCY with out_valid high; a new vector can be taken every II cycles.
// in_data: 2 x Q6.3 (6 bits each, element 0 in the least significant bits).
// out_data: 1 x Q10.6 (10 bits each, element 0 in the least significant bits).
`timescale 1ns / 1ps
`default_nettype none
module tiny_tanh (
    input  wire                  clk,
    input  wire                  rst,
    input  wire                  in_valid,
    output wire                  in_ready,
    input  wire [11:0] in_data,
    output reg                   out_valid,
    output wire [9:0] out_data
);
    // ---- valid pipe: tap k is high k cycles after a vector was taken ----
    wire n_accept = in_valid & in_ready;
    reg [9:1] n_vp;
    always @(posedge clk) begin
        if (rst) n_vp <= 9'd0;
        else n_vp <= {n_vp[8:1], n_accept};
    end
    assign in_ready = ~rst & ~(|n_vp[2:1]);
    always @(posedge clk) begin
        if (rst) out_valid <= 1'b0;
        else out_valid <= n_vp[9];
    end

    // ---- datapath ----
    wire signed [5:0] n0_in0 = in_data[5:0];
    reg signed [5:0] n1_in0_q;
    always @(posedge clk) if (rst) n1_in0_q <= 6'd0; else if (n_accept) n1_in0_q <= n0_in0;
    wire signed [5:0] n2_in1 = in_data[11:6];
    reg signed [5:0] n3_in1_q;
    always @(posedge clk) if (rst) n3_in1_q <= 6'd0; else if (n_accept) n3_in1_q <= n2_in1;
    wire signed [5:0] n4_fc1_u1_bias = $signed(6'h10);
    wire signed [6:0] n5_fc1_u2_bias = $signed(7'h40);
    wire [7:0] n6_fc1_u0_a0_sa = {{2{n3_in1_q[5]}}, n3_in1_q};
    wire n6_fc1_u0_a0_sa_unused = &{1'b0, n6_fc1_u0_a0_sa[0:0]};
    wire [6:0] n6_fc1_u0_a0_h;
    tiny_tanh_add #(.W(7), .SUB(0)) u_n6_fc1_u0_a0 (.a(n6_fc1_u0_a0_sa[7:1]), .b({{1{n1_in0_q[5]}}, n1_in0_q}), .s(n6_fc1_u0_a0_h));
    wire signed [7:0] n6_fc1_u0_a0 = {n6_fc1_u0_a0_h, n3_in1_q[0:0]};
    wire signed [9:0] n7_fc1_u0_a1 = ($signed({{2{n6_fc1_u0_a0[7]}}, n6_fc1_u0_a0}) <<< 2);
    wire signed [8:0] n8_fc1_u1_a0 = $signed({{3{n4_fc1_u1_bias[5]}}, n4_fc1_u1_bias}) - ($signed({{3{n3_in1_q[5]}}, n3_in1_q}) <<< 2);
    wire [6:0] n9_fc1_u1_a0_h;
    tiny_tanh_add #(.W(7), .SUB(1)) u_n9_fc1_u1_a0 (.a({{1{n3_in1_q[5]}}, n3_in1_q}), .b({{1{n1_in0_q[5]}}, n1_in0_q}), .s(n9_fc1_u1_a0_h));
    wire signed [6:0] n9_fc1_u1_a0 = n9_fc1_u1_a0_h;
    wire [11:0] n10_fc1_u1_a1_sa = {{3{n8_fc1_u1_a0[8]}}, n8_fc1_u1_a0};
    wire n10_fc1_u1_a1_sa_unused = &{1'b0, n10_fc1_u1_a1_sa[3:0]};
    wire [7:0] n10_fc1_u1_a1_h;
    tiny_tanh_add #(.W(8), .SUB(0)) u_n10_fc1_u1_a1 (.a(n10_fc1_u1_a1_sa[11:4]), .b({{1{n9_fc1_u1_a0[6]}}, n9_fc1_u1_a0}), .s(n10_fc1_u1_a1_h));
    wire signed [11:0] n10_fc1_u1_a1 = {n10_fc1_u1_a1_h, n8_fc1_u1_a0[3:0]};
    wire signed [7:0] n11_fc1_u2_a0 = -$signed({{2{n3_in1_q[5]}}, n3_in1_q}) + $signed({{1{n5_fc1_u2_bias[6]}}, n5_fc1_u2_bias});
    wire [8:0] n12_fc1_u2_a0_h;
    tiny_tanh_add #(.W(9), .SUB(1)) u_n12_fc1_u2_a0 (.a({{{1{n1_in0_q[5]}}, n1_in0_q}, 2'd0}), .b({{3{n1_in0_q[5]}}, n1_in0_q}), .s(n12_fc1_u2_a0_h));
    wire signed [8:0] n12_fc1_u2_a0 = n12_fc1_u2_a0_h;
    wire [11:0] n13_fc1_u2_a1_sa = {{4{n11_fc1_u2_a0[7]}}, n11_fc1_u2_a0};
    wire n13_fc1_u2_a1_sa_unused = &{1'b0, n13_fc1_u2_a1_sa[2:0]};
    wire [8:0] n13_fc1_u2_a1_h;
    tiny_tanh_add #(.W(9), .SUB(0)) u_n13_fc1_u2_a1 (.a(n13_fc1_u2_a1_sa[11:3]), .b(n12_fc1_u2_a0), .s(n13_fc1_u2_a1_h));
    wire signed [11:0] n13_fc1_u2_a1 = {n13_fc1_u2_a1_h, n11_fc1_u2_a0[2:0]};
    wire signed [9:0] n14_fc1_u0_r_q = n7_fc1_u0_a1;
    wire signed [10:0] n14_fc1_u0_r = $signed({{1{n14_fc1_u0_r_q[9]}}, n14_fc1_u0_r_q});
    wire signed [11:0] n15_fc1_u1_r_q = n10_fc1_u1_a1;
    wire signed [10:0] n15_fc1_u1_r = n15_fc1_u1_r_q[10:0];
    wire n15_fc1_u1_r_q_unused = &{1'b0, n15_fc1_u1_r_q[11:11]};
    wire signed [11:0] n16_fc1_u2_r_q = n13_fc1_u2_a1;
    wire signed [10:0] n16_fc1_u2_r = n16_fc1_u2_r_q[10:0];
    wire n16_fc1_u2_r_q_unused = &{1'b0, n16_fc1_u2_r_q[11:11]};
    reg signed [10:0] n17_fc1_y0;
    always @(posedge clk) if (rst) n17_fc1_y0 <= 11'd0; else if (n_vp[1]) n17_fc1_y0 <= n14_fc1_u0_r;
    reg signed [10:0] n18_fc1_y1;
    always @(posedge clk) if (rst) n18_fc1_y1 <= 11'd0; else if (n_vp[1]) n18_fc1_y1 <= n15_fc1_u1_r;
    reg signed [10:0] n19_fc1_y2;
    always @(posedge clk) if (rst) n19_fc1_y2 <= 11'd0; else if (n_vp[1]) n19_fc1_y2 <= n16_fc1_u2_r;
    wire signed [10:0] n20_fc1_tanh_l0_xm = ({11{n_vp[2]}} & n17_fc1_y0) | ({11{n_vp[3]}} & n19_fc1_y2);
    wire signed [10:0] n21_fc1_tanh_ix_x = n20_fc1_tanh_l0_xm;
    wire signed [11:0] n21_fc1_tanh_ix_s = $signed({n21_fc1_tanh_ix_x[10], n21_fc1_tanh_ix_x}) + $signed({8'd0, {4{n21_fc1_tanh_ix_x[10]}}});
    wire signed [7:0] n21_fc1_tanh_ix_t = n21_fc1_tanh_ix_s[11:4];
    wire n21_fc1_tanh_ix_s_unused = &{1'b0, n21_fc1_tanh_ix_s[3:0]};
    wire signed [8:0] n21_fc1_tanh_ix_w = $signed({{1{n21_fc1_tanh_ix_t[7]}}, n21_fc1_tanh_ix_t});
    wire signed [8:0] n21_fc1_tanh_ix_i = (n21_fc1_tanh_ix_w < $signed(9'h1e0)) ? $signed(9'h0) : (n21_fc1_tanh_ix_w > $signed(9'h1f)) ? $signed(9'h3f) : n21_fc1_tanh_ix_w + $signed(9'h20);
    wire [5:0] n21_fc1_tanh_ix = n21_fc1_tanh_ix_i[5:0];
    wire n21_fc1_tanh_ix_i_unused = &{1'b0, n21_fc1_tanh_ix_i[8:6]};
    wire signed [7:0] n22_fc1_tanh_l0_rom;
    tiny_tanh_rom0 u_n22_fc1_tanh_l0_rom (.clk(clk), .en((n_vp[2] | n_vp[3])), .addr(n21_fc1_tanh_ix), .q(n22_fc1_tanh_l0_rom));
    reg signed [7:0] n23_fc1_tanh_e0_st;
    always @(posedge clk) if (n_vp[3]) n23_fc1_tanh_e0_st <= n22_fc1_tanh_l0_rom;
    reg signed [7:0] n24_fc1_tanh_y0;
    always @(posedge clk) if (rst) n24_fc1_tanh_y0 <= 8'd0; else if (n_vp[4]) n24_fc1_tanh_y0 <= n23_fc1_tanh_e0_st;
    reg signed [7:0] n25_fc1_tanh_y2;
    always @(posedge clk) if (rst) n25_fc1_tanh_y2 <= 8'd0; else if (n_vp[4]) n25_fc1_tanh_y2 <= n22_fc1_tanh_l0_rom;
    wire signed [10:0] n26_fc1_tanh_ix_x = n18_fc1_y1;
    wire signed [11:0] n26_fc1_tanh_ix_s = $signed({n26_fc1_tanh_ix_x[10], n26_fc1_tanh_ix_x}) + $signed({8'd0, {4{n26_fc1_tanh_ix_x[10]}}});
    wire signed [7:0] n26_fc1_tanh_ix_t = n26_fc1_tanh_ix_s[11:4];
    wire n26_fc1_tanh_ix_s_unused = &{1'b0, n26_fc1_tanh_ix_s[3:0]};
    wire signed [8:0] n26_fc1_tanh_ix_w = $signed({{1{n26_fc1_tanh_ix_t[7]}}, n26_fc1_tanh_ix_t});
    wire signed [8:0] n26_fc1_tanh_ix_i = (n26_fc1_tanh_ix_w < $signed(9'h1e0)) ? $signed(9'h0) : (n26_fc1_tanh_ix_w > $signed(9'h1f)) ? $signed(9'h3f) : n26_fc1_tanh_ix_w + $signed(9'h20);
    wire [5:0] n26_fc1_tanh_ix = n26_fc1_tanh_ix_i[5:0];
    wire n26_fc1_tanh_ix_i_unused = &{1'b0, n26_fc1_tanh_ix_i[8:6]};
    wire signed [7:0] n27_fc1_tanh_l1_rom;
    tiny_tanh_rom0 u_n27_fc1_tanh_l1_rom (.clk(clk), .en(n_vp[2]), .addr(n26_fc1_tanh_ix), .q(n27_fc1_tanh_l1_rom));
    reg signed [7:0] n28_fc1_tanh_y1;
    always @(posedge clk) if (rst) n28_fc1_tanh_y1 <= 8'd0; else if (n_vp[4]) n28_fc1_tanh_y1 <= n27_fc1_tanh_l1_rom;
    wire signed [7:0] n29_fc2_d0_xm = ({8{n_vp[5]}} & n24_fc1_tanh_y0) | ({8{n_vp[6]}} & n28_fc1_tanh_y1) | ({8{n_vp[7]}} & n25_fc1_tanh_y2);
    reg signed [7:0] n30_fc2_d0_xr;
    always @(posedge clk) if (rst) n30_fc2_d0_xr <= 8'd0; else n30_fc2_d0_xr <= n29_fc2_d0_xm;
    wire [1:0] n31_fc2_phase = {n_vp[7], n_vp[6]};
    wire signed [6:0] n32_fc2_d0_wr;
    tiny_tanh_rom1 u_n32_fc2_d0_wr (.clk(clk), .en(1'b1), .addr(n31_fc2_phase), .q(n32_fc2_d0_wr));
    wire signed [12:0] n33_fc2_d0_m = $signed({{5{n30_fc2_d0_xr[7]}}, n30_fc2_d0_xr}) * $signed({{6{n32_fc2_d0_wr[6]}}, n32_fc2_d0_wr});
    wire signed [10:0] n34_fc2_d0_b0 = $signed(11'h200);
    wire [0:0] n35_fc2_d0_one = 1'h1;
    wire [0:0] n36_fc2_d0_startm = ({1{n_vp[5]}} & n35_fc2_d0_one);
    reg [0:0] n37_fc2_d0_start;
    always @(posedge clk) if (rst) n37_fc2_d0_start <= 1'd0; else n37_fc2_d0_start <= $signed(n36_fc2_d0_startm);
    wire signed [13:0] n38_fc2_d0_fb = n37_fc2_d0_start ? {{3{n34_fc2_d0_b0[10]}}, n34_fc2_d0_b0} : n40_fc2_d0_acc;
    wire signed [13:0] n39_fc2_d0_s = $signed({{1{n33_fc2_d0_m[12]}}, n33_fc2_d0_m}) + n38_fc2_d0_fb;
    reg signed [13:0] n40_fc2_d0_acc;
    always @(posedge clk) if (rst) n40_fc2_d0_acc <= 14'd0; else n40_fc2_d0_acc <= n39_fc2_d0_s;
    wire signed [13:0] n41_fc2_d0_r_x = n40_fc2_d0_acc;
    wire signed [6:0] n41_fc2_d0_r_q = $signed(n41_fc2_d0_r_x[13:7]);
    wire n41_fc2_d0_r_x_unused = &{1'b0, n41_fc2_d0_r_x[6:0]};
    wire signed [9:0] n41_fc2_d0_r = $signed({{3{n41_fc2_d0_r_q[6]}}, n41_fc2_d0_r_q});
    reg signed [9:0] n42_fc2_y0;
    always @(posedge clk) if (n_vp[9]) n42_fc2_y0 <= n41_fc2_d0_r;

    assign out_data = n42_fc2_y0;
endmodule
`default_nettype wire
